// SPDX-License-Identifier: Apache-2.0
// recon_slope_report: where a board's dense surface is lost or wrong, by surface slope (a report, not a
// test). Per slope bin (angle between the true normal and the line of sight): which pairs deliver a depth
// within 0.1 mm of the truth and which a wrong one, and what the fusion keeps, what speckle removal and hole
// filling change (three reconstructions of the same shot), with the rig calibrated from the sim's
// calibration shots.
//
//   bench/recon/recon_slope_report [--scene checkerboard_cylinder|checkerboard_flat] [--set KEY=VALUE]…
//   (--set: sim parameters on top of the clean renders, e.g. realism.paper_grain=false)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "core/recon/reconstructor.h"
#include "tests/core/support/sim_calibration.h"
#include "tests/core/support/sim_support.h"
#include "tests/core/support/truth_errors.h"

namespace {

using namespace mvhsi;

int fail(const Status& s) {
  std::fprintf(stderr, "recon_slope_report: %s\n", messageOf(s).c_str());
  return 1;
}

int report(const std::string& scene, const std::map<std::string, std::string>& params) {
  auto rig = testing::calibratedSimRig();
  if (!rig.ok()) return fail(rig.status());
  auto cyl = testing::renderSimScene(scene, params, true);
  if (!cyl.ok()) return fail(cyl.status());
  const auto& shot = (*cyl)->shots[0];
  const auto dist = testing::trueSurfaceDistance(shot.truth);
  const auto slope_of = testing::trueSurfaceSlopeDeg(shot.truth);
  const int object_id = shot.truth["object_id"].get<int>();
  recon::ReconstructionOptions fused_only, no_fill, full;
  fused_only.speckle_max_area_mm2 = 0;
  fused_only.fill.max_radius_mm = 0;
  no_fill.fill.max_radius_mm = 0;
  std::vector<recon::Reconstruction> runs;
  for (const auto* o : {&fused_only, &no_fill, &full}) {
    auto rec = recon::Reconstructor::create(*rig, *o);
    if (!rec.ok()) return fail(rec.status());
    auto r = (*rec)->reconstruct(shot.image);
    if (!r.ok()) return fail(r.status());
    runs.push_back(std::move(*r));
  }
  const auto& cloud = runs[2].cloud;
  const calib::CameraModel centre = rig->viewCamera(views::View::kCentre);
  const cv::Mat mask = rig->layout.viewMask(views::View::kCentre);
  constexpr double kEdges[] = {0, 30, 40, 50, 60, 70, 80, 90};
  constexpr int B = 7;
  const int P = static_cast<int>(runs[2].pair_depth_mm.size());
  int region[B] = {}, any_ok[B] = {}, pair_ok[B][4] = {}, pair_bad[B][4] = {}, stage_ok[B][3] = {},
      stage_bad[B][3] = {};
  std::vector<cv::Point2d> px;
  std::vector<cv::Point> where;
  for (int v = 0; v < cloud.size().height; ++v)
    for (int u = 0; u < cloud.size().width; ++u) {
      const int x = u + cloud.roi.x, y = v + cloud.roi.y;
      if (!mask.at<uint8_t>(v, u) || shot.view_id.at<uint8_t>(y, x) != 0 ||
          shot.object_id.at<uint8_t>(y, x) != object_id)
        continue;
      px.emplace_back(u, v);
      where.emplace_back(u, v);
    }
  const auto rays = centre.normalise(px);
  for (size_t i = 0; i < where.size(); ++i) {
    const int u = where[i].x, v = where[i].y, x = u + cloud.roi.x, y = v + cloud.roi.y;
    const cv::Vec3f tp = shot.point.at<cv::Vec3f>(y, x);
    if (!std::isfinite(tp[0])) continue;
    const double slope = slope_of(cv::Vec3d(tp[0], tp[1], tp[2]));
    int b = 0;
    while (b < B - 1 && slope >= kEdges[b + 1]) ++b;
    ++region[b];
    bool any = false;
    for (int k = 0; k < P; ++k) {
      const float z = runs[2].pair_depth_mm[static_cast<size_t>(k)].at<float>(v, u);
      if (!std::isfinite(z)) continue;
      const bool ok = std::abs(dist(cv::Vec3d(rays[i].x * z, rays[i].y * z, z))) <= 0.1;
      any |= ok;
      ++(ok ? pair_ok : pair_bad)[b][k];
    }
    any_ok[b] += any;
    for (int s = 0; s < 3; ++s) {
      if (!runs[static_cast<size_t>(s)].cloud.valid(u, v)) continue;
      const cv::Vec3f p = runs[static_cast<size_t>(s)].cloud.xyz.at<cv::Vec3f>(v, u);
      ++(std::abs(dist(cv::Vec3d(p[0], p[1], p[2]))) <= 0.1 ? stage_ok : stage_bad)[b][s];
    }
  }
  std::printf(
      "slope bin: region share | any pair ok | per pair ok/bad (L R T B) | fused ok/bad | +speckle ok/bad | "
      "+fill ok/bad\n");
  int total = 0;
  for (int b = 0; b < B; ++b) total += region[b];
  for (int b = 0; b < B; ++b) {
    const double n = std::max(region[b], 1);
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
  const auto e = testing::surfaceErrors(cloud, *rig, shot, object_id, dist);
  std::printf(
      "%s: region %d px, coverage %.4f (matched %.4f), RMS over the best 95 %% %.4f mm, over all %.4f mm\n",
      scene.c_str(), e.region, e.coverage, double(e.matched) / std::max(e.region, 1), e.rms_best95_mm,
      e.rms_all_mm);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Where the render cache lives and which sources key it (as tests/support/test_main.cpp does).
  ::setenv("MVHSI_SOURCE_DIR", MVHSI_BENCH_SOURCE_DIR, 0);
  ::setenv("MVHSI_BUILD_DIR", MVHSI_BENCH_BUILD_DIR, 0);
  std::string scene = "checkerboard_cylinder";
  auto params = testing::cleanParams();
  for (int i = 1; i < argc; ++i) {
    const char* eq = i + 1 < argc ? std::strchr(argv[i + 1], '=') : nullptr;
    if (std::strcmp(argv[i], "--scene") == 0 && i + 1 < argc) {
      scene = argv[++i];
    } else if (std::strcmp(argv[i], "--set") == 0 && eq) {
      params[std::string(argv[i + 1], static_cast<size_t>(eq - argv[i + 1]))] = eq + 1;
      ++i;
    } else {
      std::fprintf(stderr, "usage: %s [--scene NAME] [--set KEY=VALUE]…\n", argv[0]);
      return 2;
    }
  }
  return report(scene, params);
}
