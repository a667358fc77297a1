// SPDX-License-Identifier: Apache-2.0
// processCapture (the processing pipeline) end to end on synthetic captures: oximetry only (no rig / no
// DSLR), and with an injected surface whose centre view is a known warp of the CCD scene, so per-vertex StO2
// has a ground truth.
#include "core/pipeline/pipeline.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/io/ply.h"
#include "core/io/tiff.h"
#include "core/pipeline/surface_provider.h"
#include "core/views/multiview.h"
#include "tests/core/fusion/synthetic_capture.h"
#include "tests/core/oximetry/forward_model.h"
#include "tests/core/pipeline/foreign_readers.h"
#include "tests/core/recon/synthetic_scene.h"
#include "tests/core/registration/texture.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::pipeline {
namespace {

using mvhsi::testing::TempDir;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

const cv::Size kCcd(320, 240), kCentre(400, 300);
constexpr double kLeftSto2 = 0.4, kRightSto2 = 0.9;
constexpr int kBoundaryX = 160;

// The scene: StO2 0.4 left of CCD column 160, 0.9 right of it; the scattering offset a = 0.15 + 0.35·texture
// makes the bands textured (for registration) and is cancelled by the fit. R = 10^−a·R(a = 0) exactly, so the
// fine-grid forward model runs once per StO2.
struct Scene {
  std::vector<cv::Mat> reflectance;
  cv::Mat texture;
  cv::Matx33d ccd_to_centre;
};

Scene makeScene(uint64_t seed = 5) {
  Scene s;
  s.texture = mvhsi::testing::texture(kCcd, seed);
  const auto table = spectral::ExtinctionTable::prahl();
  const std::vector<double> wl = {520, 540, 560, 576, 600};
  const mvhsi::testing::ForwardModel fm(wl, std::vector<double>(5, 7.0), table);
  const auto left = fm.reflectance({kLeftSto2, 1e-5, 0.0, 0.0, 0.0});
  const auto right = fm.reflectance({kRightSto2, 1e-5, 0.0, 0.0, 0.0});
  for (int k = 0; k < 5; ++k) {
    cv::Mat R(kCcd, CV_32F);
    for (int y = 0; y < kCcd.height; ++y) {
      for (int x = 0; x < kCcd.width; ++x) {
        const double a = 0.15 + 0.35 * s.texture.at<float>(y, x);
        R.at<float>(y, x) = static_cast<float>(std::pow(10.0, -a) * (x < kBoundaryX ? left[k] : right[k]));
      }
    }
    s.reflectance.push_back(R);
  }
  const double ang = 2.0 * CV_PI / 180.0, sc = 1.12;
  s.ccd_to_centre = cv::Matx33d(sc * std::cos(ang), -sc * std::sin(ang), 25.0, sc * std::sin(ang),
                                sc * std::cos(ang), 12.0, 0, 0, 1);
  return s;
}

calib::CameraModel centreCamera() {
  calib::CameraModel c;
  c.image_size = kCentre;
  c.K = cv::Matx33d(800, 0, 199.5, 0, 800, 149.5, 0, 0, 1);
  return c;
}

// The DSLR centre view: the same texture (darker where the scene absorbs), warped, as 8-bit BGR.
cv::Mat centreView(const Scene& s, bool flat = false) {
  cv::Mat g;
  cv::warpPerspective(1.0 - 0.7 * s.texture, g, cv::Mat(s.ccd_to_centre), kCentre, cv::INTER_CUBIC,
                      cv::BORDER_CONSTANT, cv::Scalar(0.5));
  cv::Mat g8;
  g.convertTo(g8, CV_8U, 255.0);
  if (flat) g8.setTo(128);
  cv::Mat bgr;
  cv::cvtColor(g8, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

// A plane 200 mm in front of the centre camera, one point every 4 centre-view pixels.
SurfaceProvider planeProvider(const Scene& scene, bool flat_view = false, int* calls = nullptr,
                              bool triangles = false) {
  return [=](const fs::path&, const fs::path&, const fs::path& out_dir,
             const ProgressFn& progress) -> StatusOr<Surface> {
    if (calls) ++*calls;
    progress("reconstruction", 0.5, "halfway");
    Surface s;
    s.centre_camera = centreCamera();
    s.centre_view = centreView(scene, flat_view);
    std::vector<float> us, vs, pairs;  // the provenance layers a reconstruction gives, in their PLY types
    for (int v = 0; v < kCentre.height; v += 4) {
      for (int u = 0; u < kCentre.width; u += 4) {
        const float z = 200.0f;
        s.ply.positions.emplace_back((u - 199.5f) / 800.0f * z, (v - 149.5f) / 800.0f * z, z);
        s.ply.colors.emplace_back(128, 128, 128);
        us.push_back(float(u)), vs.push_back(float(v)), pairs.push_back(4.0f);
      }
    }
    s.ply.properties = {{"pairs", pairs, io::PlyType::kUInt8},
                        {"u_px", us, io::PlyType::kUInt16},
                        {"v_px", vs, io::PlyType::kUInt16}};
    const int cols = (kCentre.width + 3) / 4, rows = (kCentre.height + 3) / 4;
    for (int r = 0; triangles && r + 1 < rows; ++r) {
      for (int c = 0; c + 1 < cols; ++c) {
        const int i = r * cols + c;
        s.ply.faces.emplace_back(i, i + 1, i + cols);
        s.ply.faces.emplace_back(i + 1, i + cols + 1, i + cols);
      }
    }
    s.report = {{"points", s.ply.positions.size()}};
    (void)writeFileAtomic(out_dir / "surface.txt", "reconstruction output\n");
    s.files.push_back(out_dir / "surface.txt");
    return s;
  };
}

ProgressFn recorder(std::vector<double>* fractions) {
  return [fractions](std::string_view, double f, std::string_view) { fractions->push_back(f); };
}

TEST(FuseCapture, OximetryOnlyWithoutRigAndSaysSo) {
  TempDir root;
  const Scene scene = makeScene();
  mvhsi::testing::CaptureSpec spec;
  spec.reflectance = scene.reflectance;
  const fs::path dir = mvhsi::testing::writeCapture(root.path(), spec);
  std::vector<double> fractions;
  VirtualClock clock;
  int calls = 0;
  PipelineOptions plain;
  plain.diffusion_calibration = false;  // Beer–Lambert scene: no diffusion calibration curve
  auto r = processCapture(dir, plain, planeProvider(scene, false, &calls), recorder(&fractions), clock);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(calls, 0);  // no rig: no reconstruction attempted
  EXPECT_FALSE(r->fused);
  EXPECT_THAT(r->results["reconstruction"]["skipped"].get<std::string>(), HasSubstr("no rig calibration"));
  EXPECT_TRUE(r->results["complete"].get<bool>());  // everything that was asked for
  // Half 40 %, half 90 %.
  EXPECT_NEAR(r->results["oximetry"]["mean_sto2"].get<double>(), 0.65, 0.01);
  EXPECT_THAT(r->results["oximetry"]["regularised"]["pixel_scale_source"].get<std::string>(),
              HasSubstr("nominal"));
  EXPECT_EQ(r->results["oximetry"]["mask_counts"]["tissue"].get<long long>(),
            r->results["oximetry"]["tissue"]["pixels"].get<long long>());
  EXPECT_EQ(r->results["oximetry"]["valid_fraction"].get<double>(), 1.0);
  // Progress is monotone and ends at 1.
  ASSERT_FALSE(fractions.empty());
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
  // results.json lists every file with its real checksum; it is the last output.
  ASSERT_EQ(r->outputs.back(), dir / "processed/results.json");
  const auto& files = r->results["files"];
  // sto2, thb, regularised, quality, the mask, the preview (the residual map only with keep.diagnostics)
  EXPECT_EQ(files.size(), 6u);
  for (const auto& f : files) {
    const fs::path p = dir / "processed" / f["path"].get<std::string>();
    EXPECT_EQ(sha256File(p).value(), f["sha256"].get<std::string>()) << p;
  }
  const auto on_disk = nlohmann::json::parse(readFile(dir / "processed/results.json").value());
  EXPECT_EQ(on_disk["capture_id"], spec.id);

  // A DSLR-less capture with a rig: still oximetry only, with the reason.
  PipelineOptions with_rig = plain;
  with_rig.rig = root / "rig.yml";
  auto r2 = processCapture(dir, with_rig, planeProvider(scene, false, &calls), {}, clock);
  ASSERT_TRUE(r2.ok()) << r2.status();
  EXPECT_EQ(calls, 0);
  EXPECT_THAT(r2->results["fusion"]["skipped"].get<std::string>(), HasSubstr("no DSLR shot"));
}

// The acceptance on synthetic data: StO2 arrives on the right vertices.
TEST(FuseCapture, StO2OnTheSurfaceMatchesTheScene) {
  TempDir root;
  const Scene scene = makeScene();
  mvhsi::testing::CaptureSpec spec;
  spec.reflectance = scene.reflectance;
  spec.dslr = cv::Mat(30, 40, CV_8U, cv::Scalar(1));  // the shot itself is the provider's business here
  const fs::path dir = mvhsi::testing::writeCapture(root.path(), spec);
  PipelineOptions o;
  o.diffusion_calibration = false;  // Beer–Lambert scene
  o.rig = root / "rig.yml";
  o.out_dir = root / "out";
  VirtualClock clock;
  std::vector<double> fractions;
  auto r = processCapture(dir, o, planeProvider(scene), recorder(&fractions), clock);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->fused) << r->results.dump(2);
  EXPECT_TRUE(r->warnings.empty());
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  const auto& reg = r->results["registration"];
  EXPECT_GE(reg["inliers"].get<int>(), 50);
  EXPECT_LT(reg["rms_px"].get<double>(), 1.0);
  // The shown map's kernel is scaled by this registration and the surface's depth, not the nominal CCD.
  const auto& shown = r->results["oximetry"]["regularised"];
  EXPECT_THAT(shown["pixel_scale_source"].get<std::string>(), HasSubstr("registration"));
  EXPECT_NEAR(shown["sigma_px"].get<double>() * shown["pixel_mm"].get<double>(),
              shown["sigma_mm"].get<double>(), 1e-9);

  auto ply = io::readPly(root / "out/surface_oximetry.ply");
  ASSERT_TRUE(ply.ok()) << ply.status();
  const io::PlyProperty* sto2 = ply->property("sto2");
  const io::PlyProperty* quality = ply->property("quality");
  ASSERT_NE(sto2, nullptr);
  ASSERT_NE(quality, nullptr);
  ASSERT_NE(ply->property("thb"), nullptr);
  const cv::Matx33d Hinv = scene.ccd_to_centre.inv();
  const auto cam = centreCamera();
  int checked = 0, outside = 0;
  for (size_t i = 0; i < ply->vertexCount(); ++i) {
    const cv::Point2d px = cam.project(cv::Point3d(ply->positions[i]));
    const cv::Vec3d c = Hinv * cv::Vec3d(px.x, px.y, 1.0);
    const double cx = c[0] / c[2], cy = c[1] / c[2];
    if (cx < -1 || cy < -1 || cx > kCcd.width || cy > kCcd.height) {
      ++outside;
      EXPECT_EQ(quality->values[i], static_cast<float>(spectral::kQualityOutsideView));
      continue;
    }
    // Away from the StO2 step by more than the registration error (< 1 px) plus the bilinear footprint (1
    // px).
    if (cx < 1 || cy < 1 || cx > kCcd.width - 2 || cy > kCcd.height - 2 ||
        std::abs(cx - (kBoundaryX - 0.5)) < 3)
      continue;
    const double truth = cx < kBoundaryX ? kLeftSto2 : kRightSto2;
    // Noise free, 7 nm: the passband nonlinearity leaves ≤ ~1 pp (0.26 pp RMS over the sweep), 12-bit counts
    // add ±0.5 DN of ~1500 → < 0.3 pp.
    ASSERT_NEAR(sto2->values[i], truth, 0.015) << "vertex " << i << " at CCD (" << cx << ", " << cy << ")";
    ++checked;
  }
  EXPECT_GT(checked, 3000);
  EXPECT_GT(outside, 100);
  // One fused surface: red/green/blue show StO2, the DSLR colour is kept as texture_*, flags are uchar.
  ASSERT_EQ(ply->colors.size(), ply->vertexCount());
  const io::PlyProperty* texture_red = ply->property("texture_red");
  ASSERT_NE(texture_red, nullptr);
  EXPECT_EQ(texture_red->type, io::PlyType::kUInt8);
  EXPECT_EQ(texture_red->values[0], 128.f);  // planeProvider's grey
  EXPECT_EQ(quality->type, io::PlyType::kUInt8);
  // The scene's two StO2 levels get colours of their own, none of them the texture's grey.
  std::set<int> low, high;  // packed colours of vertices near 40 % and near 90 %
  for (size_t i = 0; i < ply->vertexCount(); ++i) {
    const cv::Vec3b c = ply->colors[i];
    const int packed = (c[0] << 16) | (c[1] << 8) | c[2];
    if (std::abs(sto2->values[i] - kLeftSto2) < 0.02) low.insert(packed);
    if (std::abs(sto2->values[i] - kRightSto2) < 0.02) high.insert(packed);
  }
  ASSERT_FALSE(low.empty());
  ASSERT_FALSE(high.empty());
  for (int c : low) EXPECT_EQ(high.count(c), 0u);
  constexpr int kGrey = (128 << 16) | (128 << 8) | 128;
  EXPECT_EQ(low.count(kGrey) + high.count(kGrey), 0u);
  EXPECT_FALSE(fs::exists(root / "out/surface_sto2_colour.ply"));
  EXPECT_FALSE(fs::exists(root / "out/centre_sto2.tif"));  // only with keep.centre_sto2
  // The per-pixel diagnostics only with keep.diagnostics; the surface carries the residual per point.
  EXPECT_FALSE(fs::exists(root / "out/oximetry_residual.tif"));
  ASSERT_NE(ply->property("residual"), nullptr);
  EXPECT_TRUE(fs::exists(root / "out/centre_overlay.png"));
  // The reconstruction's own files are listed in results.json too.
  EXPECT_THAT(r->results["files"].dump(), HasSubstr("surface.txt"));
  EXPECT_TRUE(r->results["complete"].get<bool>());
}

TEST(FuseCapture, KeepListsParse) {
  const auto all = parseKeep("mesh,centre-sto2,diagnostics,cloud");
  ASSERT_TRUE(all.ok());
  EXPECT_TRUE(all->cloud && all->mesh && all->centre_sto2 && all->diagnostics);
  for (const char* none : {"", "none"}) {
    const auto k = parseKeep(none);
    ASSERT_TRUE(k.ok());
    EXPECT_FALSE(k->cloud || k->mesh || k->centre_sto2 || k->diagnostics);
  }
  const auto bad = parseKeep("cloud,meshes");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(bad.status()), HasSubstr("'meshes'"));
}

// Every TIFF of the capture (bands, references, the DSLR shot) and of processed/ (maps), and the fused PLY,
// open in other readers than ours with the same values: OpenCV's cv::imread, tifffile and meshio.
TEST(FuseCapture, OutputsOpenInCommonTools) {
  TempDir root;
  const Scene scene = makeScene();
  mvhsi::testing::CaptureSpec spec;
  spec.reflectance = scene.reflectance;
  spec.dslr = cv::Mat(30, 40, CV_8UC3, cv::Scalar(10, 20, 30));
  const fs::path dir = mvhsi::testing::writeCapture(root.path(), spec);
  PipelineOptions o;
  o.diffusion_calibration = false;  // Beer–Lambert scene
  o.rig = root / "rig.yml";
  o.keep.centre_sto2 = true;
  o.keep.diagnostics = true;
  VirtualClock clock;
  auto r = processCapture(dir, o, planeProvider(scene, false, nullptr, true), {}, clock);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->fused);
  const auto check = mvhsi::testing::prepareForeignReadCheck(dir, root / "dumps", /*compressed=*/true);
  EXPECT_THAT(check.failures, ::testing::IsEmpty());
  // bands, white, dark; DSLR; oximetry maps (sto2, thb, residual, quality, mask, regularised); centre_sto2
  EXPECT_EQ(check.tiffs, 5 * 3 + 1 + 6 + 1);
  EXPECT_EQ(check.plys, 1);
  const fs::path log = root / "readers.log";
  const int rc =
      std::system(fmt::format("/usr/bin/python3 {}/tests/tools/read_with_common_tools.py {} > {} 2>&1",
                              MVHSI_TEST_SOURCE_DIR, check.manifest.string(), log.string())
                      .c_str());
  EXPECT_EQ(rc, 0) << readFile(log).value_or("(no log)");
  EXPECT_THAT(readFile(log).value_or(""), HasSubstr("24 files read identically, 0 differ"));
}

TEST(FuseCapture, RegistrationFailureKeepsOximetryAndReportsIt) {
  TempDir root;
  const Scene scene = makeScene();
  mvhsi::testing::CaptureSpec spec;
  spec.reflectance = scene.reflectance;
  spec.dslr = cv::Mat(30, 40, CV_8U, cv::Scalar(1));
  const fs::path dir = mvhsi::testing::writeCapture(root.path(), spec);
  PipelineOptions o;
  o.diffusion_calibration = false;  // Beer–Lambert scene
  o.rig = root / "rig.yml";
  VirtualClock clock;
  auto r = processCapture(dir, o, planeProvider(scene, true), {}, clock);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(r->fused);
  ASSERT_EQ(r->warnings.size(), 1u);
  EXPECT_THAT(r->warnings[0], HasSubstr("registration failed"));
  EXPECT_FALSE(r->results["complete"].get<bool>());
  EXPECT_TRUE(fs::exists(dir / "processed/oximetry_sto2.tif"));
  // Without fusion the surface is kept as the reconstruction's own PLY (here a cloud: no triangles), listed.
  EXPECT_TRUE(fs::exists(dir / "processed/reconstruction/cloud.ply"));
  EXPECT_THAT(r->results["files"].dump(), HasSubstr("reconstruction/cloud.ply"));
  EXPECT_FALSE(fs::exists(dir / "processed/surface_oximetry.ply"));

  // A stored transform (as the rig calibration would carry) makes it work without matching.
  registration::Registration stored;
  stored.moving_to_fixed = scene.ccd_to_centre;
  ASSERT_TRUE(registration::saveRegistration(root / "reg.json", stored).ok());
  o.registration_file = root / "reg.json";
  auto r2 = processCapture(dir, o, planeProvider(scene, true), {}, clock);
  ASSERT_TRUE(r2.ok()) << r2.status();
  EXPECT_TRUE(r2->fused);
  EXPECT_EQ(r2->results["registration"]["source"].get<std::string>(), (root / "reg.json").string());
  EXPECT_GT(r2->results["fusion"]["valid_vertices"].get<int>(), 3000);
}

TEST(FuseCapture, RegionsAndFatalErrors) {
  TempDir root;
  const Scene scene = makeScene();
  mvhsi::testing::CaptureSpec spec;
  spec.reflectance = scene.reflectance;
  const fs::path dir = mvhsi::testing::writeCapture(root.path(), spec);
  ASSERT_TRUE(writeFileAtomic(root / "regions.json", R"({"regions":[
      {"name":"left","frame":"ccd","polygon":[[10,10],[140,10],[140,230],[10,230]]},
      {"name":"drawn","polygon":[[10,10],[100,10],[100,100]]}]})")
                  .ok());
  PipelineOptions o;
  o.diffusion_calibration = false;  // Beer–Lambert scene
  o.regions = root / "regions.json";
  VirtualClock clock;
  auto r = processCapture(dir, o, {}, {}, clock);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->results["regions"].size(), 1u);
  EXPECT_NEAR(r->results["regions"][0]["mean_sto2"].get<double>(), kLeftSto2, 0.01);
  EXPECT_LT(r->results["regions"][0]["sd_sto2"].get<double>(), 0.01);
  EXPECT_THAT(r->warnings.at(0), HasSubstr("region 'drawn' is drawn on the centre view"));

  // No white reference: oximetry is impossible, which is an error with the reason.
  mvhsi::testing::CaptureSpec nowhite = spec;
  nowhite.id = "nowhite";
  nowhite.white = false;
  const fs::path d2 = mvhsi::testing::writeCapture(root.path(), nowhite);
  auto bad = processCapture(d2, {}, {}, {}, clock);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(bad.status()), HasSubstr("no white reference"));
}

// The real reconstruction provider with a corrupt rig registration sidecar (a truncated
// rig.registration.json): the reconstruction and its outputs are unaffected, the registration falls back to
// SIFT matching with a warning naming the file, and the surface still gets its StO2.
TEST(FuseCapture, CorruptRegistrationSidecarCostsOnlyTheStoredTransform) {
  TempDir root;
  VirtualClock clock;
  views::Rig rig = mvhsi::testing::rigOf(mvhsi::testing::scaledPaperRig(4.0), 160.3, 185.0);
  rig.identity = calib::newCalibrationIdentity(clock, "rig");
  ASSERT_TRUE(views::writeRig(root / "rig.yml", &rig).ok());
  const mvhsi::testing::PlaneSurface plane(cv::Vec3d(0.03, -0.02, 1.0), 172.0);
  const cv::Mat shot = mvhsi::testing::renderMultiview(rig, plane, 1.5, 9, 2);
  // The CCD sees the centre view's texture (same pixel grid: the true registration is the identity) with a
  // tissue spectrum; a brightness factor only shifts the absorbance baseline.
  auto split = views::splitMultiview(shot, rig.layout);
  ASSERT_TRUE(split.ok()) << split.status();
  cv::Mat grey;
  cv::cvtColor(split->view[static_cast<size_t>(views::viewIndex(views::View::kCentre))], grey,
               cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_32F, 0.7 / 255.0, 0.3);
  const auto table = spectral::ExtinctionTable::prahl();
  const mvhsi::testing::ForwardModel fm({520, 540, 560, 576, 600}, std::vector<double>(5, 7.0), table);
  const auto R = fm.reflectance({0.6, 1e-5, 0.0, 0.0, 0.0});
  mvhsi::testing::CaptureSpec spec;
  for (double r : R) spec.reflectance.push_back(grey * r);
  spec.dslr = cv::Mat(1, 1, CV_8U, cv::Scalar(0));  // replaced by the rendered shot below
  const fs::path dir = mvhsi::testing::writeCapture(root.path(), spec);
  ASSERT_TRUE(io::writeTiff(dir / "dslr/multiview.tiff", shot).ok());
  const fs::path sidecar = registrationSidecar(root / "rig.yml");
  ASSERT_TRUE(writeFileAtomic(sidecar, "{\"schema\": \"mvhsi.registration/1\", \"moving_to_fi").ok());

  PipelineOptions o;
  o.rig = root / "rig.yml";
  o.diffusion_calibration = false;  // Beer–Lambert scene
  recon::ReconstructionOptions ro;
  ro.mesh_step = 2;
  auto r = processCapture(dir, o, reconstructionProvider(ro, clock), {}, clock);
  ASSERT_TRUE(r.ok()) << r.status();
  const nlohmann::json& res = r->results;
  ASSERT_FALSE(res.at("reconstruction").contains("error")) << res["reconstruction"];
  for (const char* f : {"reconstruction/depth.tiff", "reconstruction/surface_quality.tiff",
                        "reconstruction/results.json", "surface_oximetry.ply"}) {
    EXPECT_TRUE(fs::exists(dir / "processed" / f)) << f;
  }
  // By default the fused surface is the one PLY: no dense cloud, no mesh repeating its vertices; the
  // per-pixel diagnostics are not written (the surface has confidence and spread_mm per point).
  for (const char* f : {"reconstruction/mesh.ply", "reconstruction/cloud.ply", "surface_sto2_colour.ply",
                        "reconstruction/confidence.tiff", "reconstruction/spread.tiff"})
    EXPECT_FALSE(fs::exists(dir / "processed" / f)) << f;
  auto surface = io::readPly(dir / "processed/surface_oximetry.ply");
  ASSERT_TRUE(surface.ok()) << surface.status();
  for (const char* p : {"confidence", "spread_mm", "pairs", "filled", "surface_quality", "u_px", "v_px"})
    EXPECT_NE(surface->property(p), nullptr) << p;
  // Pixel coordinates and flags in the narrowest type that holds them.
  EXPECT_EQ(surface->property("u_px")->type, io::PlyType::kUInt16);
  EXPECT_EQ(surface->property("surface_quality")->type, io::PlyType::kUInt8);
  ASSERT_EQ(r->warnings.size(), 1u) << res["warnings"];
  EXPECT_THAT(r->warnings[0], HasSubstr(sidecar.string()));
  EXPECT_THAT(r->warnings[0], HasSubstr("falling back to SIFT"));
  ASSERT_TRUE(res.contains("registration"));
  EXPECT_THAT(res.at("registration").value("warning", std::string()), HasSubstr(sidecar.string()));
  EXPECT_EQ(res.at("registration").value("source", std::string()), "sift");
  EXPECT_TRUE(r->fused);
  EXPECT_FALSE(res.at("complete").get<bool>());  // the warning stands until the sidecar is fixed
  EXPECT_GT(res.at("fusion").value("valid_fraction", 0.0), 0.5);
}

}  // namespace
}  // namespace mvhsi::pipeline
