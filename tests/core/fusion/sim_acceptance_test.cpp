// SPDX-License-Identifier: Apache-2.0
// Acceptance on the simulated rig (sim/, physically based: diffusion-theory tissue, instrument spectra,
// noise, lens distortion, the CCD's own pose and lens): the blood-phantom recipes come out in the right order
// with the right values, the CCD registers onto the DSLR centre view, and the fused surface of the tube
// phantom carries the phantom's StO2. The rig calibration is the simulator's truth (what a perfect `mvhsi
// calibrate` gives), so these tests measure oximetry, registration and fusion, not the calibration.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "core/base/atomic_file.h"
#include "core/base/clock.h"
#include "core/io/ply.h"
#include "core/io/tiff.h"
#include "core/oximetry/oximetry_run.h"
#include "core/pipeline/pipeline.h"
#include "core/pipeline/surface_provider.h"
#include "sim/render_output.h"
#include "sim/scene_library.h"
#include "tests/core/fusion/sim_rig.h"
#include "tests/core/spectral/run_mvhsi.h"
#include "tests/core/spectral/temp_dir.h"

namespace mvhsi::fusion {
namespace {

namespace fs = std::filesystem;

Status render(const std::string& scene, std::map<std::string, std::string> overrides, const fs::path& out) {
  auto setup = sim::SceneLibrary::builtin().load(scene, overrides);
  if (!setup.ok()) return setup.status();
  sim::RenderOutputOptions o;
  o.truth = sim::TruthLevel::Compact;
  o.spectral = 1;  // also for the checkerboard (a calibration scene)
  return sim::writeSceneRender(*setup, o, out);
}

// A smaller rig with the same field of view: pixel pitch scaled with the sensor size, so the renders take
// seconds, not minutes. The optics, the CCD's pose and lens, noise and spectra are the simulator's defaults.
std::map<std::string, std::string> smallRig(int dslr_div, int ccd_div) {
  return {{"dslr.width", std::to_string(4288 / dslr_div)},
          {"dslr.height", std::to_string(2848 / dslr_div)},
          {"dslr.pixel_pitch_mm", fmt::format("{}", 0.0055 * dslr_div)},
          {"ccd.width", std::to_string(1344 / ccd_div)},
          {"ccd.height", std::to_string(1024 / ccd_div)},
          {"ccd.pixel_pitch_mm", fmt::format("{}", 0.00645 * ccd_div)}};
}

double truthSto2(const fs::path& shot) {
  return nlohmann::json::parse(readFile(shot / "truth/shot.json").value())["sto2"].get<double>();
}

cv::Mat page(const fs::path& p) {
  auto pages = io::readTiffPages(p);
  EXPECT_TRUE(pages.ok()) << pages.status();
  return pages.ok() ? pages->front().image : cv::Mat();
}

double median(std::vector<float> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// StO2 values of the phantom's CCD pixels (truth object id 1).
std::vector<float> phantomValues(const cv::Mat& sto2, const cv::Mat& object_id) {
  std::vector<float> v;
  for (int y = 0; y < sto2.rows; ++y) {
    for (int x = 0; x < sto2.cols; ++x) {
      const int id = object_id.depth() == CV_8U ? object_id.at<uint8_t>(y, x) : object_id.at<uint16_t>(y, x);
      if (id == 1 && std::isfinite(sto2.at<float>(y, x))) v.push_back(sto2.at<float>(y, x));
    }
  }
  return v;
}

// Allowed error of a calibrated StO2 at truth S: the simulator contains effects the calibration's forward
// model leaves out (specular reflection of the polycarbonate wall, Fresnel 5 %; the milk's own absorption;
// the ring light's geometry), worth up to kRawAllowance in the uncalibrated estimate; the curve's local slope
// dS/dŜ turns that into StO2, plus half the curve's own spread over its prior.
constexpr double kRawAllowance = 0.03;
double tolerance(const oximetry::Sto2Calibration& cal, double S) {
  const auto& e = cal.estimates();
  const int k = std::clamp(static_cast<int>(std::lround(S * 100)), 2, 98);
  const double slope = 0.04 / std::max(1e-3, e[static_cast<size_t>(k + 2)] - e[static_cast<size_t>(k - 2)]);
  return kRawAllowance * slope + 0.005 * cal.spreadPp();
}

// Seven recipes on a 336×256 CCD (the DSLR shot is rendered small: only the spectral frames matter here).
TEST(SimAcceptance, BloodPhantomRecipesInOrderWithTheRightValues) {
  mvhsi::testing::TempDir dir;
  auto params = smallRig(8, 4);
  params["recipe"] = "0";
  ASSERT_TRUE(render("blood_phantom", params, dir.path()).ok());
  const auto table = spectral::ExtinctionTable::prahl();
  std::vector<double> truth, calibrated, raw;
  oximetry::Sto2Calibration cal;
  for (int r = 1; r <= 7; ++r) {
    const fs::path shot = dir / fmt::format("recipe_{}", r);
    oximetry::OximetryRequest req;
    req.cube = shot;
    auto run = oximetry::runOximetry(req, table);
    ASSERT_TRUE(run.ok()) << run.status();
    cal = run->sto2_calibration;
    const cv::Mat id = page(shot / "truth/ccd_object_id.tiff");
    ASSERT_EQ(id.size(), run->maps.sto2.size());
    const auto v = phantomValues(run->maps.sto2, id);
    ASSERT_GT(v.size(), 5000u);
    truth.push_back(truthSto2(shot));
    calibrated.push_back(median(v));
    req.diffusion_calibration = false;
    raw.push_back(median(phantomValues(oximetry::runOximetry(req, table)->maps.sto2, id)));
    RecordProperty(fmt::format("recipe_{}", r), fmt::format("truth {:.3f} calibrated {:.3f} raw {:.3f}",
                                                            truth.back(), calibrated.back(), raw.back()));
  }
  for (size_t i = 0; i < truth.size(); ++i) {
    EXPECT_NEAR(calibrated[i], truth[i], tolerance(cal, truth[i]))
        << "recipe " << i + 1 << " (raw Beer–Lambert estimate " << raw[i] << ")";
    if (i == 0) continue;
    // Order: falling with the dose. Recipes 3 and 4 have the same dose; 6 and 7 differ by < 1 pp (both
    // deoxygenated) and only need not be inverted beyond the median's noise.
    if (truth[i - 1] - truth[i] > 0.05) {
      EXPECT_LT(calibrated[i], calibrated[i - 1]) << "recipe " << i + 1;
      EXPECT_LT(raw[i], raw[i - 1]) << "recipe " << i + 1 << " uncalibrated";
    } else {
      EXPECT_NEAR(calibrated[i], calibrated[i - 1], 0.02) << "recipes " << i << " and " << i + 1;
    }
  }
}

// The accuracy figure on the simulated rig: per-pixel StO2 RMSE over the phantom pixels of the seven
// recipes (StO2 0.99 … 0) and per patch (the median of each phantom), at the simulator's own SNR (auto
// exposure puts the white at ~70 % of full scale, so the per-pixel SNR does not depend on the reduced CCD
// size), for both passbands. Goal (issue 5): ≤ 3 pp with the LCTF, calibrated. The uncalibrated
// (Beer–Lambert) figure is reported beside it. The rig renders tissue with its photon Monte Carlo (the
// default `tissue.model`, docs/sim-rig.md §5.2), which the calibration's δ-P1 forward model does not share
// (docs/oximetry.md §5.5). The third run renders the phantom with Farrell's diffusion theory instead
// (`tissue.model: diffusion`), a world whose reflectance is 30–80 % too high at this phantom's µa/µs′ of
// 0.2–0.8: reported, and bounded by physics as in tests/core/oximetry/mismatched_model_test.cpp (the
// calibration must remove at least half of the raw error).
TEST(SimAcceptance, Sto2RmseOverTheRecipesForBothPassbands) {
  const auto table = spectral::ExtinctionTable::prahl();
  for (const std::string run_name : {"lctf", "ol490", "lctf-diffusion"}) {
    const std::string mode = run_name == "ol490" ? "ol490" : "lctf";
    const bool diffusion = run_name == "lctf-diffusion";
    mvhsi::testing::TempDir dir;
    auto params = smallRig(8, 4);
    params["recipe"] = "0";
    params["spectral.mode"] = mode;
    if (diffusion) params["tissue.model"] = "diffusion";
    ASSERT_TRUE(render("blood_phantom", params, dir.path()).ok()) << run_name;
    double se_cal = 0, se_raw = 0, se_patch = 0, se_patch_raw = 0;
    size_t n = 0;
    for (int r = 1; r <= 7; ++r) {
      const fs::path shot = dir / fmt::format("recipe_{}", r);
      const double truth = truthSto2(shot);
      const cv::Mat id = page(shot / "truth/ccd_object_id.tiff");
      oximetry::OximetryRequest req;
      req.cube = shot;
      auto cal = oximetry::runOximetry(req, table);
      ASSERT_TRUE(cal.ok()) << cal.status();
      req.diffusion_calibration = false;
      auto raw = oximetry::runOximetry(req, table);
      ASSERT_TRUE(raw.ok()) << raw.status();
      // Same pixels in both: those valid in both maps.
      double s_c = 0, s2_c = 0;
      size_t n_r = 0;
      std::vector<float> patch, patch_raw;
      for (int y = 0; y < id.rows; ++y) {
        for (int x = 0; x < id.cols; ++x) {
          const int oid = id.depth() == CV_8U ? id.at<uint8_t>(y, x) : id.at<uint16_t>(y, x);
          const float c = cal->maps.sto2.at<float>(y, x), u = raw->maps.sto2.at<float>(y, x);
          if (oid != 1 || !std::isfinite(c) || !std::isfinite(u)) continue;
          se_cal += (c - truth) * (c - truth);
          se_raw += (u - truth) * (u - truth);
          s_c += c;
          s2_c += static_cast<double>(c) * c;
          ++n;
          ++n_r;
          patch.push_back(c);
          patch_raw.push_back(u);
        }
      }
      const double mean_c = s_c / std::max<size_t>(1, n_r);
      const double median_c = median(patch);
      se_patch += (median_c - truth) * (median_c - truth);
      const double median_raw = median(std::move(patch_raw));
      se_patch_raw += (median_raw - truth) * (median_raw - truth);
      std::printf(
          "  %s recipe %d: truth %.3f, calibrated median %.3f, mean %.3f, per-pixel SD %.3f (%zu px)\n",
          run_name.c_str(), r, truth, median_c, mean_c,
          std::sqrt(std::max(0.0, s2_c / std::max<size_t>(1, n_r) - mean_c * mean_c)), n_r);
    }
    ASSERT_GT(n, 7u * 5000u) << mode;
    const double rmse_cal = std::sqrt(se_cal / static_cast<double>(n));
    const double rmse_raw = std::sqrt(se_raw / static_cast<double>(n));
    const double rmse_patch = std::sqrt(se_patch / 7.0);
    std::printf(
        "StO2 RMSE over 7 recipes, %s: patch medians %.2f pp (uncalibrated %.2f pp); per pixel (%zu): "
        "calibrated %.2f pp, uncalibrated %.2f pp\n",
        run_name.c_str(), 100 * rmse_patch, 100 * std::sqrt(se_patch_raw / 7.0), n, 100 * rmse_cal,
        100 * rmse_raw);
    RecordProperty(run_name + "_rmse_pp",
                   fmt::format("calibrated {:.2f} raw {:.2f}", 100 * rmse_cal, 100 * rmse_raw));
    if (diffusion) {
      EXPECT_LE(rmse_patch, 0.5 * std::sqrt(se_patch_raw / 7.0)) << "diffusion-theory phantom";
    } else if (mode == "lctf") {
      // Patches: the median of each phantom's ~37 000 pixels (the clamp to [0, 1] biases means, not medians).
      // Single pixels are noise-limited on this dark phantom (SD ≈ 12 pp, measured), reported only.
      EXPECT_LE(rmse_patch, 0.03) << "issue 5 goal: ≤ 3 pp with the LCTF passband";
    }
  }
}

fs::path onlyShot(const fs::path& render_dir) {
  for (const auto& e : fs::directory_iterator(render_dir)) {
    if (fs::exists(e.path() / "manifest.json")) return e.path();
  }
  return {};
}

// Against the truth: where the simulator says each CCD pixel's surface point lands in the DSLR image, over
// every second CCD pixel, sorted (centre-view px). Only CCD pixels that see the scene directly: the CCD sits
// behind the tube too, and its edge pixels look through the mirrors (their surface points lie elsewhere in
// the DSLR image). Empty if the truth cannot be read.
std::vector<float> errorsAgainstTruth(const fs::path& shot, const registration::Registration& reg,
                                      const cv::Rect& roi) {
  auto uv = io::readTiff(shot / "truth/ccd_dslr_uv.tiff", {.channels = io::TiffChannels::kData});
  auto ccd_view = io::readTiff(shot / "truth/ccd_view_id.tiff", {.channels = io::TiffChannels::kData});
  std::vector<float> err;
  if (!uv.ok() || !ccd_view.ok()) return err;
  for (int y = 0; y < uv->rows; y += 2) {
    for (int x = 0; x < uv->cols; x += 2) {
      if (ccd_view->at<uint8_t>(y, x) != 0) continue;
      const cv::Vec2f t = uv->at<cv::Vec2f>(y, x);
      const cv::Point2d c(t[0] - roi.x, t[1] - roi.y);
      if (!std::isfinite(t[0]) || c.x < 0 || c.y < 0 || c.x > roi.width - 1 || c.y > roi.height - 1) continue;
      const cv::Point2d p = reg.apply(cv::Point2d(x, y));
      err.push_back(static_cast<float>(std::hypot(p.x - c.x, p.y - c.y)));
    }
  }
  std::sort(err.begin(), err.end());
  return err;
}

// Registration on a textured target, then the tube phantom (recipe 2, StO2 77 %) end to end.
//
// The phantom is a milky tube on a dark ground. A perfectly smooth tube cannot be measured by passive stereo:
// its only texture would be the wall's specular highlights, which move with the viewpoint, so their matches
// lie off the surface and the reconstruction's evidence rules reject them (docs/reconstruction.md §3). The
// paper did reconstruct its tube (Fig. 12a), so its surface had texture of its own; here it carries a faint
// albedo mottling (`surface_texture_contrast` 3 %, the skin model's pore contrast: undissolved milk powder, a
// scuffed wall), spectrally flat so that the oximetry does not see it. SIFT still finds almost nothing on the
// tube (measured on the smooth tube: 13 features in the CCD image, 0 in the centre view). As in the paper
// (§4.2: cameras aligned and co-registered by a calibration procedure), the CCD → centre-view transform is
// measured once on a textured target at the target plane (the flat checkerboard, rendered by the same rig)
// and reused: `mvhsi fuse --registration`. Half-resolution DSLR (2144×1424) and CCD (672×512), same fields of
// view.
TEST(SimAcceptance, RegistrationOnATargetAndTheFusedTubePhantom) {
  mvhsi::testing::TempDir dir;
  const auto rig_params = smallRig(2, 2);
  ASSERT_TRUE(render("wound_model", rig_params, dir / "board").ok());
  auto phantom_params = rig_params;
  phantom_params["recipe"] = "2";
  phantom_params["surface_texture_contrast"] = "0.03";
  ASSERT_TRUE(render("blood_phantom", phantom_params, dir / "phantom").ok());
  // Same rig in both renders (the scenes change no rig parameter): the CCD's pose and lens must agree.
  const auto board_truth = nlohmann::json::parse(readFile(dir / "board/rig_truth.json").value());
  const auto phantom_truth = nlohmann::json::parse(readFile(dir / "phantom/rig_truth.json").value());
  ASSERT_EQ(board_truth["ccd"], phantom_truth["ccd"]);
  auto rig = mvhsi::testing::rigFromSimTruth(dir / "phantom/rig_truth.json", 145.0, 205.0);
  ASSERT_TRUE(rig.ok()) << rig.status();
  ASSERT_TRUE(views::writeRig(dir / "rig.yml", &*rig).ok());
  const cv::Rect roi = rig->layout.roi[static_cast<size_t>(views::viewIndex(views::View::kCentre))];

  // 1. SIFT on the textured target, as an operator does once per rig set-up: CCD reflectance band mean ↔ DSLR
  // centre view; the result goes to the rig's sidecar, which every later `mvhsi fuse --rig` picks up.
  const fs::path board = onlyShot(dir / "board");
  ASSERT_FALSE(board.empty());
  const auto reg_run = mvhsi::testing::runMvhsi(
      fmt::format("register --capture {} --rig {}", board.string(), (dir / "rig.yml").string()), dir.path());
  ASSERT_EQ(reg_run.exit_code, 0) << reg_run.err;
  auto reg = registration::loadRegistration(pipeline::registrationSidecar(dir / "rig.yml"));
  ASSERT_TRUE(reg.ok()) << reg.status();
  RecordProperty("board_registration", fmt::format("inliers {} of {} matches, rms {:.3f} px", reg->inliers,
                                                   reg->matches, reg->rms_px));
  std::vector<float> err = errorsAgainstTruth(board, *reg, roi);
  ASSERT_GT(err.size(), 10000u);
  const double med = err[err.size() / 2], p95 = err[err.size() * 95 / 100];
  RecordProperty("board_registration_vs_truth_px",
                 fmt::format("median {:.3f} p95 {:.3f} max {:.3f}", med, p95, err.back()));
  // The 0.5 px on the median; the tail is the two lenses' different distortion, which a homography
  // cannot represent (DSLR k1 −0.095 vs CCD −0.045: ~1 px apart at the corners of the half-resolution view).
  EXPECT_LT(med, 0.5);
  EXPECT_LT(p95, 1.5);
  // 2. The phantom, exactly as the daemon runs it (plus the rig): reconstruction + oximetry + the stored
  // registration + fusion, JSON progress lines.
  const fs::path shot = dir / "phantom/recipe_2";
  const auto fuse_run =
      mvhsi::testing::runMvhsi(fmt::format("fuse {} --rig {} --out {} --progress json", shot.string(),
                                           (dir / "rig.yml").string(), (shot / "processed").string()),
                               dir.path());
  ASSERT_EQ(fuse_run.exit_code, 0) << fuse_run.err;
  const std::string last_line = fuse_run.out.substr(fuse_run.out.rfind('\n', fuse_run.out.size() - 2) + 1);
  const auto done = nlohmann::json::parse(last_line);
  ASSERT_TRUE(done["ok"].get<bool>()) << last_line;
  EXPECT_TRUE(done["fused"].get<bool>()) << last_line;
  EXPECT_TRUE(done["complete"].get<bool>()) << last_line;
  const auto results = nlohmann::json::parse(readFile(shot / "processed/results.json").value());
  EXPECT_EQ(results["registration"]["source"].get<std::string>(),
            pipeline::registrationSidecar(dir / "rig.yml").string());
  RecordProperty("fused_surface", results["fusion"].dump());

  // Per-vertex StO2 on the phantom (truth: dslr_object_id at the vertex's centre-view pixel).
  auto ply = io::readPly(shot / "processed/surface_oximetry.ply");
  ASSERT_TRUE(ply.ok()) << ply.status();
  const auto* sto2 = ply->property("sto2");
  const auto* u = ply->property("u_px");
  const auto* v = ply->property("v_px");
  ASSERT_TRUE(sto2 && u && v);
  auto dslr_id = io::readTiff(shot / "truth/dslr_object_id.tiff", {.channels = io::TiffChannels::kData});
  ASSERT_TRUE(dslr_id.ok()) << dslr_id.status();
  std::vector<float> on_phantom;
  size_t phantom_vertices = 0;
  for (size_t i = 0; i < ply->vertexCount(); ++i) {
    const int fx = static_cast<int>(std::lround(u->values[i])) + roi.x;
    const int fy = static_cast<int>(std::lround(v->values[i])) + roi.y;
    if (fx < 0 || fy < 0 || fx >= dslr_id->cols || fy >= dslr_id->rows || dslr_id->at<uint8_t>(fy, fx) != 1)
      continue;
    ++phantom_vertices;
    if (std::isfinite(sto2->values[i])) on_phantom.push_back(sto2->values[i]);
  }
  const double truth = truthSto2(shot);
  // Enough vertices for the median below: per-pixel StO2 SD on this phantom is ≈ 12 pp, so N ≥ 500 puts the
  // median's standard error (1.25·σ/√N) under 0.7 pp.
  ASSERT_GT(phantom_vertices, 500u);
  const double covered = static_cast<double>(on_phantom.size()) / static_cast<double>(phantom_vertices);
  const double vmed = median(on_phantom);
  RecordProperty("phantom_vertices", fmt::format("{} ({:.1f} % with StO2), median StO2 {:.3f}, truth {:.3f}",
                                                 phantom_vertices, 100.0 * covered, vmed, truth));
  // Vertices at the silhouette may take background CCD pixels within the registration error; the bulk of the
  // phantom must carry values.
  EXPECT_GT(covered, 0.9);
  oximetry::OximetryRequest req;
  req.cube = shot;
  const auto ccd_run = oximetry::runOximetry(req, spectral::ExtinctionTable::prahl());
  ASSERT_TRUE(ccd_run.ok()) << ccd_run.status();
  const auto& cal = ccd_run->sto2_calibration;
  // For the report: the phantom's median over all its CCD pixels beside the vertices'. Measured: vertices
  // 0.779, all CCD pixels 0.738, truth 0.772; with `realism.specular: false` both 0.780. The CCD pixels' gap
  // is the polycarbonate wall's specular reflection (a spectrally flat addition the calibration does not
  // model); the vertices escape it because the evidence rules drop the highlights' matches.
  const cv::Mat ccd_id = page(shot / "truth/ccd_object_id.tiff");
  const double ccd_median = median(phantomValues(ccd_run->maps.sto2, ccd_id));
  {
    std::map<int, long long> reasons;
    for (int y = 0; y < ccd_id.rows; ++y)
      for (int x = 0; x < ccd_id.cols; ++x)
        if (ccd_id.at<uint8_t>(y, x) == 1) ++reasons[ccd_run->mask.at<uint8_t>(y, x)];
    std::string text;
    for (const auto& [r, n] : reasons) text += fmt::format("{}={} ", r, n);
    RecordProperty("phantom_mask", text);
  }
  RecordProperty("phantom_sto2",
                 fmt::format("vertices {:.3f}, all CCD pixels {:.3f}, truth {:.3f}, tolerance {:.3f}", vmed,
                             ccd_median, truth, tolerance(cal, truth)));
  EXPECT_NEAR(vmed, truth, tolerance(cal, truth));
}

// The registration at the rig's full size (1344×1024 CCD, 4288×2848 DSLR), where SIFT runs on halved images
// (RegistrationOptions::feature_scale, automatic), on the scene the daemon's simulated rig shows: one band of
// wound_model, `mvhsi register --capture` as an operator runs it. Against the truth: the 0.5 px on
// the median; p95 < 2 px, as the tail is the two lenses' different distortion (k1 −0.095 vs −0.045), ~2 px
// apart at the corners of the full-size view (~1 px on the half-resolution board above), which a homography
// cannot follow. Measured: median 0.35, p95 1.60 px (0.28 and 1.46 with feature_scale 1).
TEST(SimAcceptance, RegistrationAtTheRigsFullSizeAgainstTheTruth) {
  mvhsi::testing::TempDir dir;
  ASSERT_TRUE(render("wound_model", {{"spectral.wavelengths", "560"}}, dir / "wound").ok());
  auto rig = mvhsi::testing::rigFromSimTruth(dir / "wound/rig_truth.json", 145.0, 205.0);
  ASSERT_TRUE(rig.ok()) << rig.status();
  ASSERT_TRUE(views::writeRig(dir / "rig.yml", &*rig).ok());
  const cv::Rect roi = rig->layout.roi[static_cast<size_t>(views::viewIndex(views::View::kCentre))];
  const fs::path shot = onlyShot(dir / "wound");
  ASSERT_FALSE(shot.empty());
  const auto run =
      mvhsi::testing::runMvhsi(fmt::format("register --capture {} --rig {} --out {}", shot.string(),
                                           (dir / "rig.yml").string(), (dir / "reg.json").string()),
                               dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  auto reg = registration::loadRegistration(dir / "reg.json");
  ASSERT_TRUE(reg.ok()) << reg.status();
  const std::vector<float> err = errorsAgainstTruth(shot, *reg, roi);
  ASSERT_GT(err.size(), 100000u);
  const double med = err[err.size() / 2], p95 = err[err.size() * 95 / 100];
  RecordProperty("registration", fmt::format("inliers {} of {} matches, rms {:.3f} px", reg->inliers,
                                             reg->matches, reg->rms_px));
  RecordProperty("registration_vs_truth_px",
                 fmt::format("median {:.3f} p95 {:.3f} max {:.3f}", med, p95, err.back()));
  EXPECT_LT(med, 0.5);
  EXPECT_LT(p95, 2.0);

  // `--feature-scale 1` keeps SIFT's doubled octave: more features, within the same bounds.
  const auto full = mvhsi::testing::runMvhsi(
      fmt::format("register --capture {} --rig {} --out {} --feature-scale 1", shot.string(),
                  (dir / "rig.yml").string(), (dir / "reg1.json").string()),
      dir.path());
  ASSERT_EQ(full.exit_code, 0) << full.err;
  auto reg1 = registration::loadRegistration(dir / "reg1.json");
  ASSERT_TRUE(reg1.ok()) << reg1.status();
  const auto kp = [](const fs::path& f) {
    return nlohmann::json::parse(readFile(f).value())["keypoints_moving"].get<int>();
  };
  EXPECT_GT(kp(dir / "reg1.json"), 2 * kp(dir / "reg.json"));
  const std::vector<float> err1 = errorsAgainstTruth(shot, *reg1, roi);
  ASSERT_GT(err1.size(), 100000u);
  RecordProperty("feature_scale_1_vs_truth_px",
                 fmt::format("median {:.3f} p95 {:.3f} max {:.3f}", err1[err1.size() / 2],
                             err1[err1.size() * 95 / 100], err1.back()));
  EXPECT_LT(err1[err1.size() / 2], 0.5);
  EXPECT_LT(err1[err1.size() * 95 / 100], 2.0);
}

}  // namespace
}  // namespace mvhsi::fusion
