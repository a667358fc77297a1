// SPDX-License-Identifier: Apache-2.0
// corner_bias_report: how well the board corners are located in each view of the cylinder board (a report,
// not a test). With the sim's true rig, each view's detected corners are compared with the true projections
// of the true corners (mean and RMS, by board column and row), and the cylinder is fitted to corners
// triangulated from true and detected pixels per view subset, which separates each view's share of the
// corner-fitted diameter's error from the triangulation and the fit (exact with true pixels).
//
//   bench/recon/corner_bias_report [--set KEY=VALUE]…   (sim parameters on top of the clean renders)
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "core/metrology/corners.h"
#include "core/metrology/fit.h"
#include "tests/core/support/sim_support.h"
#include "tests/core/support/truth_errors.h"

namespace {

using namespace mvhsi;

const calib::BoardSpec kBoard{8, 8, 4.0};  // the scenes' 8×8 inner corners, 4 mm squares

cv::Vec3d vec3(const nlohmann::json& a) {
  return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

int fail(const Status& s) {
  std::fprintf(stderr, "corner_bias_report: %s\n", messageOf(s).c_str());
  return 1;
}

int report(const std::map<std::string, std::string>& params) {
  auto cyl = testing::renderSimScene("checkerboard_cylinder", params, false);
  if (!cyl.ok()) return fail(cyl.status());
  const auto& shot = (*cyl)->shots[0];
  auto rig = testing::rigFromSimTruth((*cyl)->rig_truth, 160.3, 190.0);
  if (!rig.ok()) return fail(rig.status());
  auto mc = metrology::triangulateBoardCorners(shot.image, *rig, kBoard);
  if (!mc.ok()) return fail(mc.status());
  const int N = kBoard.cornerCount();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::array<std::vector<cv::Point2d>, 5> tru, det;
  for (auto& t : tru) t.assign(static_cast<size_t>(N), {nan, nan});
  for (auto& t : det) t.assign(static_cast<size_t>(N), {nan, nan});
  for (const auto& v : shot.truth["corners_in_views"]) {
    auto view = views::parseView(v["name"].get<std::string>());
    if (!view.ok()) continue;
    const int vi = views::viewIndex(*view);
    for (int k = 0; k < N; ++k) {
      const auto& q = v["pixels"][static_cast<size_t>(k)];
      if (!q.is_null())
        tru[static_cast<size_t>(vi)][static_cast<size_t>(k)] = {q[0].get<double>(), q[1].get<double>()};
    }
  }
  const bool is_cyl = shot.truth.contains("diameter_mm");
  const double R = is_cyl ? 0.5 * shot.truth["diameter_mm"].get<double>() : 0;
  const cv::Vec3d ax = is_cyl ? vec3(shot.truth["axis_dir"]) : cv::Vec3d(),
                  ap = is_cyl ? vec3(shot.truth["axis_point"]) : cv::Vec3d();
  auto radial = [&](const cv::Point3d& p) {
    const cv::Vec3d w = cv::Vec3d(p.x, p.y, p.z) - ap;
    return cv::norm(w - w.dot(ax) * ax) - R;
  };
  for (int v = 0; v < 5; ++v) {
    double sx = 0, sy = 0, s2 = 0, model = 0;
    int n = 0;
    std::array<double, 8> cx{}, cy{}, rx{}, ry{};
    std::array<int, 8> cn{}, rn{};
    for (int id = 0; id < N; ++id) {
      const cv::Point2d o = mc->observations[static_cast<size_t>(v)][static_cast<size_t>(id)];
      if (!std::isfinite(o.x)) continue;
      int best = -1;
      double bd = 3.0;
      for (int k = 0; k < N; ++k) {
        const cv::Point2d t = tru[static_cast<size_t>(v)][static_cast<size_t>(k)];
        if (std::isfinite(t.x) && cv::norm(o - t) < bd) bd = cv::norm(o - t), best = k;
      }
      if (best < 0) continue;
      const cv::Point2d d = o - tru[static_cast<size_t>(v)][static_cast<size_t>(best)];
      det[static_cast<size_t>(v)][static_cast<size_t>(best)] = o;
      const cv::Point3d X = testing::point3(shot.truth["corners_3d"][static_cast<size_t>(best)]);
      const cv::Point3d q = v == 0 ? X : rig->mirrors[static_cast<size_t>(v - 1)].reflect(X);
      model = std::max(
          model, cv::norm(rig->camera.project(q) - tru[static_cast<size_t>(v)][static_cast<size_t>(best)]));
      sx += d.x, sy += d.y, s2 += d.dot(d), ++n;
      const int i = best % 8, j = best / 8;
      cx[static_cast<size_t>(i)] += d.x, cy[static_cast<size_t>(i)] += d.y, ++cn[static_cast<size_t>(i)];
      rx[static_cast<size_t>(j)] += d.x, ry[static_cast<size_t>(j)] += d.y, ++rn[static_cast<size_t>(j)];
    }
    std::printf("view %-6s n %2d  mean d (%+.4f, %+.4f) px  rms %.4f px  (model vs truth px max %.2g)\n",
                std::string(views::viewName(static_cast<views::View>(v))).c_str(), n, sx / std::max(n, 1),
                sy / std::max(n, 1), std::sqrt(s2 / std::max(n, 1)), model);
    std::printf("   by column i (arc):  ");
    for (int i = 0; i < 8; ++i)
      std::printf("(%+.3f,%+.3f) ", cx[i] / std::max(cn[i], 1), cy[i] / std::max(cn[i], 1));
    std::printf("\n   by row j (axial):   ");
    for (int j = 0; j < 8; ++j)
      std::printf("(%+.3f,%+.3f) ", rx[j] / std::max(rn[j], 1), ry[j] / std::max(rn[j], 1));
    std::printf("\n");
  }
  // pick(v, k): the pixel used for view v — NaN to leave the view out.
  auto fitWith = [&](const char* what, const std::function<cv::Point2d(int, int)>& pick) {
    std::vector<cv::Point3d> pts;
    double rmax = 0, rsum = 0;
    for (int k = 0; k < N; ++k) {
      std::vector<std::pair<int, cv::Point2d>> ob;
      for (int v = 0; v < 5; ++v) {
        const cv::Point2d p = pick(v, k);
        if (std::isfinite(p.x)) ob.emplace_back(v, p);
      }
      if (ob.size() < 2) continue;
      auto X = metrology::triangulateMultiview(*rig, ob);
      if (!X.ok()) continue;
      pts.push_back(*X);
      rmax = std::max(rmax, std::abs(radial(*X))), rsum += radial(*X);
    }
    if (!is_cyl) {
      auto pl = metrology::fitPlane(pts);
      std::printf("%-44s n %2zu  plane rms %.4f mm\n", what, pts.size(), pl.ok() ? pl->rms_mm : nan);
      return;
    }
    auto f = metrology::fitCylinder(pts);
    std::printf("%-44s n %2zu  diameter %+.4f mm  radial err about true axis mean %+.4f max %.4f mm\n", what,
                pts.size(), f.ok() ? f->diameter_mm() - 2 * R : nan, rsum / std::max<size_t>(pts.size(), 1),
                rmax);
  };
  auto has = [&](int v, int k) {
    return std::isfinite(det[static_cast<size_t>(v)][static_cast<size_t>(k)].x);
  };
  fitWith("true pixels, all views with truth",
          [&](int v, int k) { return tru[static_cast<size_t>(v)][static_cast<size_t>(k)]; });
  fitWith("true pixels, detected views", [&](int v, int k) {
    return has(v, k) ? tru[static_cast<size_t>(v)][static_cast<size_t>(k)] : cv::Point2d(nan, nan);
  });
  fitWith("detected pixels",
          [&](int v, int k) { return det[static_cast<size_t>(v)][static_cast<size_t>(k)]; });
  for (int w = 0; w < 5; ++w) {
    const std::string n = std::string(views::viewName(static_cast<views::View>(w)));
    fitWith(("detected " + n + " only, others true").c_str(), [&](int v, int k) {
      return !has(v, k) ? cv::Point2d(nan, nan)
             : v == w   ? det[static_cast<size_t>(v)][static_cast<size_t>(k)]
                        : tru[static_cast<size_t>(v)][static_cast<size_t>(k)];
    });
    fitWith(("detected, " + n + " true").c_str(), [&](int v, int k) {
      return !has(v, k) ? cv::Point2d(nan, nan)
             : v == w   ? tru[static_cast<size_t>(v)][static_cast<size_t>(k)]
                        : det[static_cast<size_t>(v)][static_cast<size_t>(k)];
    });
    fitWith(("detected, without " + n).c_str(), [&](int v, int k) {
      return v == w ? cv::Point2d(nan, nan) : det[static_cast<size_t>(v)][static_cast<size_t>(k)];
    });
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Where the render cache lives and which sources key it (as tests/support/test_main.cpp does).
  ::setenv("MVHSI_SOURCE_DIR", MVHSI_BENCH_SOURCE_DIR, 0);
  ::setenv("MVHSI_BUILD_DIR", MVHSI_BENCH_BUILD_DIR, 0);
  auto params = testing::cleanParams();
  for (int i = 1; i < argc; ++i) {
    const char* eq = i + 1 < argc ? std::strchr(argv[i + 1], '=') : nullptr;
    if (std::strcmp(argv[i], "--set") == 0 && eq) {
      params[std::string(argv[i + 1], static_cast<size_t>(eq - argv[i + 1]))] = eq + 1;
      ++i;
    } else {
      std::fprintf(stderr, "usage: %s [--set KEY=VALUE]…\n", argv[0]);
      return 2;
    }
  }
  return report(params);
}
