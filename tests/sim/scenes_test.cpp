// SPDX-License-Identifier: Apache-2.0
// The scene library: parameters, errors, poses, scalar truths (phantom chemistry, occlusion course, wound).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>

#include "core/io/tiff.h"
#include "sim/dslr_renderer.h"
#include "sim/render_output.h"
#include "sim/scene_library.h"
#include "sim/spectral_model.h"
#include "sim/spectral_renderer.h"
#include "test_util.h"

namespace mvhsi::sim {
namespace {

const SceneLibrary& lib() { return SceneLibrary::builtin(); }

TEST(SceneLibrary, ListsTheScenesOfTheIssue) {
  for (const char* n :
       {"calib_mono", "calib_stereo", "checkerboard_flat", "checkerboard_cylinder", "axial_series",
        "axial_series_fine", "wound_model", "blood_phantom", "finger_occlusion"}) {
    EXPECT_TRUE(lib().contains(n)) << n;
  }
}

// ccd.defocus and ccd.diffraction switch their own blur only; realism.clean switches both off.
struct CcdBlurCase {
  const char* name;
  std::map<std::string, std::string> overrides;
  bool defocus, diffraction;
};

class CcdBlurKnobs : public ::testing::TestWithParam<CcdBlurCase> {};

TEST_P(CcdBlurKnobs, DefocusAndDiffractionAreSeparate) {
  const RigConfig c = testing::rigConfig(GetParam().overrides);
  EXPECT_EQ(c.ccd.defocus, GetParam().defocus);
  EXPECT_EQ(c.ccd.diffraction, GetParam().diffraction);
}

INSTANTIATE_TEST_SUITE_P(
    SceneLibrary, CcdBlurKnobs,
    ::testing::Values(CcdBlurCase{"Defaults", {}, true, true},
                      CcdBlurCase{"NoDefocus", {{"ccd.defocus", "false"}}, false, true},
                      CcdBlurCase{"NoDiffraction", {{"ccd.diffraction", "false"}}, true, false},
                      CcdBlurCase{"Clean", {{"realism.clean", "true"}}, false, false}),
    [](const ::testing::TestParamInfo<CcdBlurCase>& info) { return std::string(info.param.name); });

TEST(SceneLibrary, BadNamesAndValuesGiveClearErrors) {
  const auto unknown = lib().load("no_such_scene", {});
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(messageOf(unknown.status()).find("calib_stereo"), std::string::npos);  // lists the scenes
  const auto bad_param = lib().load("checkerboard_flat", {{"squre_mm", "4"}});
  EXPECT_EQ(bad_param.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(bad_param.status()).find("square_mm"), std::string::npos);  // lists valid names
  EXPECT_EQ(lib().load("checkerboard_flat", {{"square_mm", "four"}}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(lib().load("checkerboard_flat", {{"square_mm", "-1"}}).status().code(),
            absl::StatusCode::kOutOfRange);
  EXPECT_EQ(lib().load("checkerboard_flat", {{"dslr.output", "jpeg"}}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(SceneLibrary, StereoCalibrationPosesLieInTheWorkingVolumeAndAreFullyVisible) {
  auto s = lib().load("calib_stereo", {});
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->shots.size(), 15u);
  const double zt = s->rig->config().target_distance_mm;
  for (const auto& shot : s->shots) {
    const auto& t = shot.truth;
    int full[5] = {0, 0, 0, 0, 0};
    for (const auto& v : t["corners_in_views"])
      if (v["id"] < 5) full[int(v["id"])] = v["visible"] == 35;
    EXPECT_TRUE(full[0] && full[1] && full[2] && (full[3] || full[4])) << shot.label;
    // Board centre inside the 40×40×10 mm working volume around the target plane.
    Vec3 c = Vec3::Zero();
    for (const auto& p : t["corners_3d"]) c += Vec3(p[0], p[1], p[2]);
    c /= 35.0;
    EXPECT_LE(std::abs(c.x()), 20.0 + 1e-9);
    EXPECT_LE(std::abs(c.y()), 20.0 + 1e-9);
    EXPECT_LE(std::abs(c.z() - zt), 5.0 + 1e-9);
  }
  // Deterministic for a seed, different for another.
  auto again = lib().load("calib_stereo", {});
  auto other = lib().load("calib_stereo", {{"seed", "2"}});
  ASSERT_TRUE(again.ok() && other.ok());
  EXPECT_EQ(again->shots[3].truth["corners_3d"], s->shots[3].truth["corners_3d"]);
  EXPECT_NE(other->shots[3].truth["corners_3d"], s->shots[3].truth["corners_3d"]);
}

TEST(SceneLibrary, FlatBoardCornerTruthIsTheProjectionOfTheCorners) {
  auto s = lib().load("checkerboard_flat", {});
  ASSERT_TRUE(s.ok()) << s.status();
  const auto& t = s->shots[0].truth;
  ASSERT_EQ(t["corners_3d"].size(), 64u);
  const CameraModel& cam = s->rig->config().dslr.camera;
  const auto& centre = t["corners_in_views"][0];
  ASSERT_EQ(centre["visible"], 64);
  for (size_t i = 0; i < 64; ++i) {
    const Vec3 p(t["corners_3d"][i][0], t["corners_3d"][i][1], t["corners_3d"][i][2]);
    Vec2 px;
    ASSERT_TRUE(cam.project(p, &px));
    EXPECT_NEAR(px.x(), double(centre["pixels"][i][0]), 1e-9);
    EXPECT_NEAR(px.y(), double(centre["pixels"][i][1]), 1e-9);
    // On the truth plane.
    const Vec3 n(t["plane"]["n"][0], t["plane"]["n"][1], t["plane"]["n"][2]);
    EXPECT_NEAR(n.dot(p), double(t["plane"]["d"]), 1e-9);
  }
}

TEST(SceneLibrary, CylinderCornersLieOnTheCylinderOfTheTrueDiameter) {
  auto s = lib().load("checkerboard_cylinder", {});
  ASSERT_TRUE(s.ok()) << s.status();
  const auto& t = s->shots[0].truth;
  EXPECT_DOUBLE_EQ(double(t["diameter_mm"]), 57.70);
  const Vec3 c(t["axis_point"][0], t["axis_point"][1], t["axis_point"][2]);
  const Vec3 a(t["axis_dir"][0], t["axis_dir"][1], t["axis_dir"][2]);
  ASSERT_EQ(t["corners_3d"].size(), 64u);
  for (const auto& q : t["corners_3d"]) {
    const Vec3 p = Vec3(q[0], q[1], q[2]) - c;
    EXPECT_NEAR((p - p.dot(a) * a).norm(), 57.70 / 2, 1e-9);
  }
  EXPECT_EQ(t["corners_in_views"][0]["visible"], 64);
}

TEST(SceneLibrary, AxialSeriesStepsAlongTheAxis) {
  for (const auto& [name, step] :
       std::vector<std::pair<std::string, double>>{{"axial_series", 0.5}, {"axial_series_fine", 0.25}}) {
    auto s = lib().load(name, {});
    ASSERT_TRUE(s.ok()) << s.status();
    ASSERT_EQ(s->shots.size(), 15u);
    for (size_t k = 1; k < 15; ++k) {
      const auto& a = s->shots[k - 1].truth["plane"];
      const auto& b = s->shots[k].truth["plane"];
      // Translating a plane by step·z changes d by step·n_z.
      EXPECT_NEAR(double(b["d"]) - double(a["d"]), step * double(a["n"][2]), 1e-9) << name;
    }
    EXPECT_NEAR(double(s->shots[14].truth["stage_offset_mm"]) - double(s->shots[0].truth["stage_offset_mm"]),
                14 * step, 1e-12);
  }
}

TEST(SceneLibrary, WoundTruthAgreesWithQuadrature) {
  auto s = lib().load("wound_model", {});
  ASSERT_TRUE(s.ok()) << s.status();
  const auto& t = s->truth;
  const double a = 9, b = 6, depth = 3, n = 4;
  EXPECT_NEAR(double(t["area_projected_mm2"]), M_PI * a * b, 1e-9);
  EXPECT_NEAR(double(t["volume_mm3"]), M_PI * a * b * depth * n / (n + 2), 1e-9);
  // 600² midpoint quadrature of the same crater: the rim is resolved to 0.03 mm → < 0.3 % of the volume.
  EXPECT_NEAR(double(t["volume_quadrature_mm3"]) / double(t["volume_mm3"]), 1.0, 3e-3);
  EXPECT_GT(double(t["area_surface_mm2"]), double(t["area_projected_mm2"]));
  EXPECT_NEAR(double(t["max_depth_mm"]), depth, 1e-12);
}

TEST(PhantomChemistry, RecipesFollowTheMassBalanceAndSeveringhaus) {
  EXPECT_NEAR(severinghausSaturation(26.8), 0.5, 0.005);  // P50 of the formula
  for (double s : {0.05, 0.3, 0.5, 0.8, 0.97})
    EXPECT_NEAR(severinghausSaturation(severinghausPo2(s)), s, 1e-12);
  const auto r = phantomRecipes(PhantomChemistry{}, {0, 0.1, 0.15, 0.15, 0.20, 0.25, 0.30});
  // docs/sim-rig.md (and the oximetry notes): pO2 ≈ 150, 42, 28, 28, 17, 1, 0 mmHg; StO2 ≈ 99, 77, 52,
  // 52, 25, 1, 0 %.
  const double po2[7] = {150, 41.7, 27.6, 27.6, 17.4, 1.26, 0.0};
  const double sto2[7] = {0.993, 0.772, 0.519, 0.519, 0.253, 0.008, 0.0};
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(r[size_t(i)].po2_mmHg, po2[i], 0.2) << i;
    EXPECT_NEAR(r[size_t(i)].sto2, sto2[i], 0.002) << i;
  }
  // A room-temperature phantom: the same probe pO2 means a higher saturation (curve shifted left).
  EXPECT_GT(po2To37C(20.0, 22.0), 20.0 * 1.5);
}

TEST(OcclusionCourse, FollowsThePublishedTimeConstants) {
  OcclusionProtocol p;
  p.vasomotion_amplitude = 0;
  const OcclusionCourse c(p);
  EXPECT_DOUBLE_EQ(c.sto2(30), 0.75);
  // Continuous at cuff inflation and release.
  EXPECT_NEAR(c.sto2(60 - 1e-6), c.sto2(60 + 1e-6), 1e-6);
  EXPECT_NEAR(c.sto2(180 - 1e-6), c.sto2(180 + 1e-6), 1e-6);
  // Initial desaturation slope (S0 − S∞)/τd: 8–15 %/min in the notes (thenar NIRS −11 to −12 %/min).
  const double slope = (c.sto2(60) - c.sto2(66)) / 6.0 * 60.0;
  EXPECT_GT(slope, 0.08);
  EXPECT_LT(slope, 0.15);
  EXPECT_NEAR(c.releaseSto2(), 0.25 + 0.5 * std::exp(-0.5), 1e-12);
  // Hyperaemic peak: baseline + 12 pp, 15–30 s after release, rising at 2–3 %/s over the first 10 s.
  EXPECT_NEAR(c.peakSto2(), 0.87, 1e-3);
  EXPECT_GT(c.peakTimeAfterReleaseS(), 15.0);
  EXPECT_LT(c.peakTimeAfterReleaseS(), 30.0);
  const double rise = (c.sto2(190) - c.sto2(180)) / 10.0;
  EXPECT_GT(rise, 0.02);
  EXPECT_LT(rise, 0.03);
  // Back near baseline by the end of the 4 min reperfusion (τr = 75 s).
  EXPECT_NEAR(c.sto2(420), 0.75, 0.02);
  // tHb: venous pooling during occlusion, hyperaemic rise after release.
  EXPECT_GT(c.thb(170), c.thb(30));
  EXPECT_GT(c.thb(205), c.thb(170));
}

TEST(SceneLibrary, FingerTruthFollowsTheCourseWithSceneTime) {
  auto s = lib().load("finger_occlusion", {});
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_TRUE(s->time_varying);
  const Scene& scene = *s->shots[0].scene;
  const Material& m = scene.materials()[0];
  ASSERT_EQ(m.kind, SpectralKind::Tissue);
  const TissueState a = m.field(Vec3::Zero(), Vec2(1, 2), 30), b = m.field(Vec3::Zero(), Vec2(1, 2), 170);
  EXPECT_LT(b.sto2, a.sto2 - 0.1);  // desaturated during occlusion
  EXPECT_EQ(s->truth["roi_course"]["samples"].size(), 421u);
}

TEST(RenderOutput, WritesACaptureDirectoryWithTruth) {
  const auto dir = std::filesystem::temp_directory_path() / "mvhsi_sim_render_output_test";
  std::filesystem::remove_all(dir);
  // A small sensor keeps the test fast; the file layout is what is checked.
  auto s = lib().load("blood_phantom", {{"recipe", "2"},
                                        {"dslr.width", "536"},
                                        {"dslr.height", "356"},
                                        {"ccd.width", "168"},
                                        {"ccd.height", "128"},
                                        {"spectral.wavelengths", "560,576"}});
  ASSERT_TRUE(s.ok()) << s.status();
  RenderOutputOptions o;
  ASSERT_TRUE(writeSceneRender(*s, o, dir).ok());
  const auto shot = dir / "recipe_2";
  for (const char* f : {"manifest.json", "dslr/multiview.tiff", "spectral/band_00_560nm.tiff",
                        "reference/white_01_576nm.tiff", "reference/dark_00_560nm.tiff", "truth/shot.json",
                        "truth/dslr_point.tiff", "truth/ccd_sto2.tiff", "truth/ccd_dslr_uv.tiff"}) {
    EXPECT_TRUE(std::filesystem::exists(shot / f)) << f;
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "rig_truth.json"));
  auto img = io::readTiff(shot / "dslr/multiview.tiff");
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img->type(), CV_8UC3);
  EXPECT_EQ(img->size(), cv::Size(536, 356));
  auto band = io::readTiff(shot / "spectral/band_00_560nm.tiff");
  ASSERT_TRUE(band.ok());
  EXPECT_EQ(band->type(), CV_16UC1);
  auto pts = io::readTiff(shot / "truth/dslr_point.tiff", {.channels = io::TiffChannels::kData});
  ASSERT_TRUE(pts.ok());
  EXPECT_EQ(pts->type(), CV_32FC3);
  auto sto2 = io::readTiff(shot / "truth/ccd_sto2.tiff", {.channels = io::TiffChannels::kData});
  ASSERT_TRUE(sto2.ok());
  // Every tissue pixel carries the recipe's StO2.
  const double expect = s->shots[0].truth["sto2"];
  int tissue = 0;
  for (int y = 0; y < sto2->rows; ++y)
    for (int x = 0; x < sto2->cols; ++x) {
      const float v = sto2->at<float>(y, x);
      if (std::isnan(v)) continue;
      ++tissue;
      EXPECT_NEAR(v, expect, 1e-6);
    }
  EXPECT_GT(tissue, 1000);
  std::filesystem::remove_all(dir);
}

TEST(CcdTruth, DslrPixelOfEachCcdPixelIsTheProjectionOfItsSurfacePoint) {
  auto s = lib().load("checkerboard_flat", {});
  ASSERT_TRUE(s.ok());
  SpectralRenderer sr(s->rig, s->shots[0].scene);
  const SpectralTruth t = sr.truth(0.0);
  const CameraModel& dslr = s->rig->config().dslr.camera;
  int n = 0;
  for (int y = 0; y < t.point.rows; y += 23)
    for (int x = 0; x < t.point.cols; x += 29) {
      const cv::Vec2f uv = t.dslr_uv.at<cv::Vec2f>(y, x);
      if (std::isnan(uv[0])) continue;
      const cv::Vec3f p = t.point.at<cv::Vec3f>(y, x);
      Vec2 px;
      ASSERT_TRUE(dslr.project(Vec3(p[0], p[1], p[2]), &px));
      EXPECT_NEAR(px.x(), uv[0], 1e-3);  // float storage of a ~2000 px coordinate
      EXPECT_NEAR(px.y(), uv[1], 1e-3);
      ++n;
    }
  EXPECT_GT(n, 500);
}

}  // namespace
}  // namespace mvhsi::sim
