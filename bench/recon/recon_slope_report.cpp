// SPDX-License-Identifier: Apache-2.0
// recon_slope_report: how good a dense reconstruction's points are, by how they were obtained and by surface
// slope (a report, not a test), on renders of the simulated rig measured with the rig calibrated from the
// sim's calibration shots.
//
// Per case: the share of the target's centre-view region that is matched (by agreeing pairs) and that is
// filled (hole filling), the error percentiles of the matched and of the filled points against the true
// surface, the matched points by the number of agreeing pairs, and all of it per slope bin (angle between the
// true normal and the line of sight); for the wound model also the wound measurement with the true and the
// automatic rim. With --stages, per slope bin also which pairs deliver a depth within 0.1 mm of the truth,
// and what the fusion keeps, what speckle removal and hole filling change (three reconstructions).
//
//   bench/recon/recon_slope_report                       the cases of issue 20: both boards with the paper
//                                                        grain off and with it on, and the wound model
//   bench/recon/recon_slope_report --scene S [--set KEY=VALUE]… [--stages]
//                                                        one scene, sim parameters on top of the clean
//                                                        renders
//   … [--recon OPTION=VALUE]… [--without-evidence-rules] [--dump DIR]
//                                                        reconstruction options changed (the evidence rules
//                                                        of docs/reconstruction.md §3 all off), images of the
//                                                        centre view, the errors and the agreeing pairs
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/metrology/wound.h"
#include "core/recon/reconstructor.h"
#include "tests/core/support/matched_errors.h"
#include "tests/core/support/sim_calibration.h"
#include "tests/core/support/sim_support.h"
#include "tests/core/support/truth_errors.h"

namespace {

using namespace mvhsi;

constexpr double kEdges[] = {0, 30, 40, 50, 60, 70, 80, 90};
constexpr int kBins = 7;

struct Case {
  std::string name, scene;
  std::map<std::string, std::string> params;
};

struct Summary {
  std::string name;
  testing::ProvenanceErrors e;
};

int fail(const Status& s) {
  std::fprintf(stderr, "recon_slope_report: %s\n", messageOf(s).c_str());
  return 1;
}

cv::Mat slopeBin(const testing::TruthSurface& t, int b) {
  return (t.slope_deg >= kEdges[b]) & (t.slope_deg < (b + 1 == kBins ? 90.01 : kEdges[b + 1]));
}

void printErrors(const char* label, const testing::ProvenanceErrors& e) {
  const auto& m = e.matched_err;
  std::printf("| %s | %d | %.3f | %.3f | %.4f | %.4f | %.4f | %.4f | %.4f | %d | %d | %.4f | %.4f | %.4f |\n",
              label, e.region, e.matchedShare(), e.filledShare(), m.rms_mm, m.p50_mm, m.p90_mm, m.p99_mm,
              m.max_mm, m.over_0p1, m.over_0p5, e.filled_err.rms_mm, e.filled_err.p99_mm,
              e.filled_err.max_mm);
}

void printProvenance(const recon::Reconstruction& r, const testing::TruthSurface& truth) {
  std::printf(
      "| slope | region px | matched share | filled share | matched RMS mm | p50 | p90 | p99 | worst | > 0.1 "
      "mm "
      "| > 0.5 mm | filled RMS mm | filled p99 | filled worst |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  printErrors("all", testing::provenanceErrors(r.cloud, truth));
  for (int b = 0; b < kBins; ++b) {
    const auto e = testing::provenanceErrors(r.cloud, truth, slopeBin(truth, b));
    if (e.region == 0) continue;
    const std::string label = fmt::format("{:.0f}–{:.0f}°", kEdges[b], kEdges[b + 1]);
    printErrors(label.c_str(), e);
  }
  const auto all = testing::provenanceErrors(r.cloud, truth);
  std::printf("\n| agreeing pairs | matched points | RMS mm | p99 | worst | > 0.1 mm | > 0.5 mm |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (int k = 1; k <= 4; ++k) {
    const auto& s = all.by_pairs[static_cast<size_t>(k)];
    std::printf("| %d | %d | %.4f | %.4f | %.4f | %d | %d |\n", k, s.n, s.rms_mm, s.p99_mm, s.max_mm,
                s.over_0p1, s.over_0p5);
  }
  int imprecise = 0;
  for (const auto& p : r.pairs) imprecise += p.imprecise;
  std::printf(
      "\nimprecise matches dropped %d; single-pair points %d: %d judged by the surface (%d kept), %d kept by "
      "visibility (removed: %d not seen best, %d window past the surface, %d weak), %d removed in all; "
      "across "
      "depth jumps removed %d, at silhouettes %d, off the surface %d; speckles removed %d; filled %d of %d "
      "unmatched view "
      "pixels; %.0f ms\n",
      imprecise, r.single_pair.candidates, r.single_pair.by_surface, r.single_pair.kept_surface,
      r.single_pair.kept_visible, r.single_pair.not_visible, r.single_pair.past_surface, r.single_pair.weak,
      r.single_pair.removed, r.jump_points, r.silhouette_points, r.off_surface_points, r.speckle_points,
      r.fill.filled, r.fill.candidates, r.total_ms);
}

// Per slope bin: each pair's depths within 0.1 mm of the truth (ok) or not (bad), and what the fusion alone,
// + speckle removal and + hole filling keep.
Status printStages(const views::Rig& rig, const testing::SimShot& shot, const testing::TruthSurface& truth,
                   const recon::ReconstructionOptions& options) {
  recon::ReconstructionOptions fused_only = options, no_fill = options, full = options;
  fused_only.speckle_max_area_mm2 = 0;
  fused_only.fill.max_radius_mm = 0;
  no_fill.fill.max_radius_mm = 0;
  std::vector<recon::Reconstruction> runs;
  for (const auto* o : {&fused_only, &no_fill, &full}) {
    MVHSI_ASSIGN_OR_RETURN(auto rec, recon::Reconstructor::create(rig, *o));
    MVHSI_ASSIGN_OR_RETURN(recon::Reconstruction r, rec->reconstruct(shot.image));
    runs.push_back(std::move(r));
  }
  const calib::CameraModel centre = rig.viewCamera(views::View::kCentre);
  const int P = static_cast<int>(runs[2].pair_depth_mm.size());
  int region[kBins] = {}, any_ok[kBins] = {}, pair_ok[kBins][4] = {}, pair_bad[kBins][4] = {},
      stage_ok[kBins][3] = {}, stage_bad[kBins][3] = {};
  std::vector<cv::Point2d> px;
  for (int v = 0; v < truth.region.rows; ++v)
    for (int u = 0; u < truth.region.cols; ++u)
      if (truth.region.at<uint8_t>(v, u)) px.emplace_back(u, v);
  const auto rays = centre.normalise(px);
  for (size_t i = 0; i < px.size(); ++i) {
    const int u = static_cast<int>(px[i].x), v = static_cast<int>(px[i].y);
    const double slope = truth.slope_deg.at<float>(v, u);
    int b = 0;
    while (b < kBins - 1 && slope >= kEdges[b + 1]) ++b;
    ++region[b];
    bool any = false;
    for (int k = 0; k < P; ++k) {
      const float z = runs[2].pair_depth_mm[static_cast<size_t>(k)].at<float>(v, u);
      if (!std::isfinite(z)) continue;
      const bool ok = std::abs(truth.distance(cv::Vec3d(rays[i].x * z, rays[i].y * z, z), u, v)) <= 0.1;
      any |= ok;
      ++(ok ? pair_ok : pair_bad)[b][k];
    }
    any_ok[b] += any;
    for (int s = 0; s < 3; ++s) {
      if (!runs[static_cast<size_t>(s)].cloud.valid(u, v)) continue;
      const cv::Vec3f p = runs[static_cast<size_t>(s)].cloud.xyz.at<cv::Vec3f>(v, u);
      ++(std::abs(truth.distance(cv::Vec3d(p[0], p[1], p[2]), u, v)) <= 0.1 ? stage_ok : stage_bad)[b][s];
    }
  }
  std::printf(
      "\nslope bin: region share | any pair ok | per pair ok/bad (L R T B) | fused ok/bad | +speckle ok/bad "
      "| "
      "+fill ok/bad\n");
  int total = 0;
  for (int b = 0; b < kBins; ++b) total += region[b];
  for (int b = 0; b < kBins; ++b) {
    if (!region[b]) continue;
    const double n = region[b];
    std::printf("%2.0f–%2.0f°: %.3f | %.3f |", kEdges[b], kEdges[b + 1], region[b] / double(total),
                any_ok[b] / n);
    for (int k = 0; k < P; ++k)
      std::printf(
          " %s %.2f/%.2f",
          std::string(views::viewName(runs[2].pairs[static_cast<size_t>(k)].view)).substr(0, 1).c_str(),
          pair_ok[b][k] / n, pair_bad[b][k] / n);
    for (int s = 0; s < 3; ++s) std::printf(" | %.3f/%.3f", stage_ok[b][s] / n, stage_bad[b][s] / n);
    std::printf("\n");
  }
  return OkStatus();
}

void printWound(const recon::Reconstruction& r, const nlohmann::json& t) {
  std::vector<cv::Point3d> rim;
  for (const auto& q : t["rim_3d"]) rim.push_back(testing::point3(q));
  const double area = t["area_projected_mm2"].get<double>(), depth = t["max_depth_mm"].get<double>(),
               volume = t["volume_mm3"].get<double>();
  auto given = metrology::measureWound(r.mesh, rim);
  auto auto_rim = metrology::detectWoundRim(r.mesh);
  const StatusOr<metrology::WoundMeasurement> automatic =
      auto_rim.ok() ? metrology::measureWound(r.mesh, *auto_rim)
                    : StatusOr<metrology::WoundMeasurement>(auto_rim.status());
  std::printf(
      "\n| wound rim | rim polygon mm² (truth %.2f) | max depth mm (truth %.2f) | total volume mm³ (truth "
      "%.2f) | "
      "mesh coverage of the rim | of the covered area filled | holes mm² |\n|---|---|---|---|---|---|---|\n",
      area, depth, volume);
  using Measured = const StatusOr<metrology::WoundMeasurement>*;
  for (auto [name, w] : {std::pair<const char*, Measured>{"true", &given}, {"automatic", &automatic}}) {
    if (!w->ok()) {
      std::printf("| %s | error: %s |\n", name, messageOf(w->status()).c_str());
      continue;
    }
    const auto& m = **w;
    std::printf(
        "| %s | %.2f (%+.2f %%) | %.4f (%+.4f) | %.2f (%+.2f %%) | %.4f | %.2f mm² (%.1f %%) | %.2f |\n",
        name, m.rim_polygon_area_mm2, 100 * (m.rim_polygon_area_mm2 / area - 1), m.max_depth_mm,
        m.max_depth_mm - depth, m.total_volume_mm3, 100 * (m.total_volume_mm3 / volume - 1), m.coverage,
        m.filled_area_mm2, 100 * m.filled_area_mm2 / std::max(m.projected_area_mm2, 1e-9), m.hole_area_mm2);
  }
}

// Images of the centre view for inspection: the view itself, |error| of every point (matched: 0 → 0.5 mm
// black → red → yellow; filled: blue; no point: white inside the target, grey outside) and the number of
// agreeing pairs (0 … 4 as grey levels).
Status dumpImages(const std::string& dir, const std::string& name, const testing::SimShot& shot,
                  const recon::Reconstruction& r, const testing::TruthSurface& truth) {
  const cv::Mat view = shot.image(r.cloud.roi).clone();
  cv::Mat err(r.cloud.size(), CV_8UC3, cv::Scalar(128, 128, 128));
  for (int v = 0; v < err.rows; ++v)
    for (int u = 0; u < err.cols; ++u) {
      if (!truth.region.at<uint8_t>(v, u)) continue;
      cv::Vec3b& e = err.at<cv::Vec3b>(v, u);
      if (!r.cloud.valid(u, v)) {
        e = {255, 255, 255};
        continue;
      }
      const cv::Vec3f p = r.cloud.xyz.at<cv::Vec3f>(v, u);
      const double d = std::min(1.0, std::abs(truth.distance(cv::Vec3d(p[0], p[1], p[2]), u, v)) / 0.5);
      if (r.cloud.pairs.at<uint8_t>(v, u) == 0)
        e = {static_cast<uint8_t>(128 + 127 * d), 0, 0};
      else
        e = {0, static_cast<uint8_t>(255 * std::max(0.0, 2 * d - 1)),
             static_cast<uint8_t>(255 * std::min(1.0, 2 * d))};
    }
  cv::Mat pairs;
  r.cloud.pairs.convertTo(pairs, CV_8U, 60);
  const std::string stem = dir + "/" + name;
  if (!cv::imwrite(stem + "_view.png", view) || !cv::imwrite(stem + "_error.png", err) ||
      !cv::imwrite(stem + "_pairs.png", pairs))
    return absl::InternalError(fmt::format("{}: cannot write the images", dir));
  return OkStatus();
}

StatusOr<Summary> runCase(const Case& c, const recon::ReconstructionOptions& options, bool stages,
                          const std::string& dump) {
  MVHSI_ASSIGN_OR_RETURN(views::Rig rig, testing::calibratedSimRig());
  MVHSI_ASSIGN_OR_RETURN(const testing::SimScene* scene, testing::renderSimScene(c.scene, c.params, true));
  const testing::SimShot& shot = scene->shots[0];
  const testing::TruthSurface truth = testing::truthSurface(rig, shot);
  MVHSI_ASSIGN_OR_RETURN(auto rec, recon::Reconstructor::create(rig, options));
  MVHSI_ASSIGN_OR_RETURN(recon::Reconstruction r, rec->reconstruct(shot.image));
  std::printf("\n## %s (%s", c.name.c_str(), c.scene.c_str());
  for (const auto& [k, v] : c.params) std::printf(" %s=%s", k.c_str(), v.c_str());
  std::printf(")\n\n");
  printProvenance(r, truth);
  if (shot.truth.contains("plane") || shot.truth.contains("axis_dir")) {
    // The dense acceptance test's figures (SimAcceptance/DenseBoard): coverage of the region and the RMS over
    // its best 95 % (pixels without a point counting as infinitely wrong).
    const auto d = testing::surfaceErrors(r.cloud, rig, shot, shot.truth["object_id"].get<int>(),
                                          testing::trueSurfaceDistance(shot.truth));
    std::printf("\ndense acceptance figures: coverage %.4f, RMS over the best 95 %% %.4f mm\n", d.coverage,
                d.rms_best95_mm);
  }
  if (shot.truth.contains("rim_3d")) printWound(r, shot.truth);
  if (stages) MVHSI_RETURN_IF_ERROR(printStages(rig, shot, truth, options));
  if (!dump.empty()) {
    std::string file = c.name;
    for (char& ch : file)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    MVHSI_RETURN_IF_ERROR(dumpImages(dump, file, shot, r, truth));
  }
  std::fflush(stdout);
  return Summary{c.name, testing::provenanceErrors(r.cloud, truth)};
}

}  // namespace

int main(int argc, char** argv) {
  // Where the render cache lives and which sources key it (as tests/support/test_main.cpp does).
  ::setenv("MVHSI_SOURCE_DIR", MVHSI_BENCH_SOURCE_DIR, 0);
  ::setenv("MVHSI_BUILD_DIR", MVHSI_BENCH_BUILD_DIR, 0);
  std::string scene, dump;
  bool stages = false;
  recon::ReconstructionOptions options;
  std::map<std::string, std::string> extra;
  for (int i = 1; i < argc; ++i) {
    const char* eq = i + 1 < argc ? std::strchr(argv[i + 1], '=') : nullptr;
    if (std::strcmp(argv[i], "--scene") == 0 && i + 1 < argc) {
      scene = argv[++i];
    } else if (std::strcmp(argv[i], "--set") == 0 && eq) {
      extra[std::string(argv[i + 1], static_cast<size_t>(eq - argv[i + 1]))] = eq + 1;
      ++i;
    } else if (std::strcmp(argv[i], "--stages") == 0) {
      stages = true;
    } else if (std::strcmp(argv[i], "--recon") == 0 && eq) {
      const std::string key(argv[i + 1], static_cast<size_t>(eq - argv[i + 1]));
      const double value = std::atof(eq + 1);
      if (key == "max_disparity_sigma_px") {
        options.max_disparity_sigma_px = value;
      } else if (key == "speckle_max_slope_deg") {
        options.speckle_max_slope_deg = value;
      } else if (key == "use_offset_bias") {
        options.use_offset_bias = value != 0;
      } else if (key == "single_pair.enabled") {
        options.single_pair.enabled = value != 0;
      } else if (key == "single_pair.min_score") {
        options.single_pair.min_score = value;
      } else if (key == "single_pair.tolerance_px") {
        options.single_pair.tolerance_px = value;
      } else if (key == "single_pair.off_surface_tolerance_px") {
        options.single_pair.off_surface_tolerance_px = value;
      } else if (key == "single_pair.max_fit_rms_mm") {
        options.single_pair.max_fit_rms_mm = value;
      } else if (key == "single_pair.max_passes") {
        options.single_pair.max_passes = static_cast<int>(value);
      } else if (key == "fusion.max_slope_factor") {
        options.fusion.max_slope_factor = value;
      } else if (key == "single_pair.support_radius_mm") {
        options.single_pair.support_radius_mm = value;
      } else if (key == "remove_jump_matches") {
        options.remove_jump_matches = value != 0;
      } else if (key == "silhouette_slope_deg") {
        options.silhouette_slope_deg = value;
      } else if (key == "fill.max_rms_mm") {
        options.fill.max_rms_mm = value;
      } else if (key == "fill.normal_rms") {
        options.fill.normal_rms = value != 0;
      } else {
        std::fprintf(stderr, "recon_slope_report: unknown --recon key '%s'\n", key.c_str());
        return 2;
      }
      ++i;
    } else if (std::strcmp(argv[i], "--without-evidence-rules") == 0) {
      options.max_disparity_sigma_px = 0;
      options.single_pair.enabled = false;
      options.single_pair.off_surface_tolerance_px = 0;
      options.remove_jump_matches = false;
      options.silhouette_slope_deg = 0;
    } else if (std::strcmp(argv[i], "--dump") == 0 && i + 1 < argc) {
      dump = argv[++i];
    } else {
      std::fprintf(
          stderr,
          "usage: %s [--scene NAME [--set KEY=VALUE]…] [--stages] [--dump DIR] [--without-evidence-rules]\n",
          argv[0]);
      return 2;
    }
  }
  const auto clean = testing::cleanParams();
  const auto grain_off = testing::merged(clean, {{"realism.paper_grain", "false"}});
  std::vector<Case> cases;
  if (!scene.empty())
    cases.push_back({scene, scene, testing::merged(clean, extra)});
  else
    cases = {{"flat, grain off", "checkerboard_flat", grain_off},
             {"cylinder, grain off", "checkerboard_cylinder", grain_off},
             {"flat, default grain", "checkerboard_flat", clean},
             {"cylinder, default grain", "checkerboard_cylinder", clean},
             {"wound model", "wound_model", clean}};
  std::vector<Summary> rows;
  for (const auto& c : cases) {
    auto s = runCase(c, options, stages, dump);
    if (!s.ok()) return fail(s.status());
    rows.push_back(*std::move(s));
  }
  std::printf(
      "\n| case | matched share (rest filled or empty) | filled share | matched: RMS mm | p99 | worst | > "
      "0.1 mm | "
      "> 0.5 mm | filled: RMS mm |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& r : rows)
    std::printf("| %s | %.3f | %.3f | %.4f | %.4f | %.4f | %.4f %% | %d | %.4f |\n", r.name.c_str(),
                r.e.matchedShare(), r.e.filledShare(), r.e.matched_err.rms_mm, r.e.matched_err.p99_mm,
                r.e.matched_err.max_mm, 100.0 * r.e.matched_err.over_0p1 / std::max(r.e.matched_err.n, 1),
                r.e.matched_err.over_0p5, r.e.filled_err.rms_mm);
  return 0;
}
