// SPDX-License-Identifier: Apache-2.0
#include "tests/core/support/truth_errors.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mvhsi::testing {

cv::Point3d point3(const nlohmann::json& a) {
  return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

CornerErrors cornerErrors(const metrology::CornerMetrology& m, const nlohmann::json& shot_truth) {
  CornerErrors e;
  for (const auto& c : m.corners) {
    double best = 1e18, dz = 0;
    for (const auto& q : shot_truth["corners_3d"]) {
      const cv::Point3d t = point3(q);
      const double d = cv::norm(c.point - t);
      if (d < best) best = d, dz = c.point.z - t.z;
    }
    e.mean_mm += best, e.mean_dz_mm += dz, e.max_mm = std::max(e.max_mm, best), ++e.n;
  }
  if (e.n) e.mean_mm /= e.n, e.mean_dz_mm /= e.n;
  return e;
}

std::vector<cv::Point3d> pointsOf(const metrology::CornerMetrology& m) {
  std::vector<cv::Point3d> p;
  for (const auto& c : m.corners) p.push_back(c.point);
  return p;
}

SurfaceErrors surfaceErrors(const recon::PointCloud& cloud, const views::Rig& rig, const SimShot& shot,
                            int object_id, const std::function<double(const cv::Vec3d&)>& signed_distance) {
  SurfaceErrors e;
  const cv::Mat mask = rig.layout.viewMask(views::View::kCentre);
  std::vector<double> abs_err;
  double sum = 0, sum2 = 0;
  for (int v = 0; v < cloud.size().height; ++v)
    for (int u = 0; u < cloud.size().width; ++u) {
      const int x = u + cloud.roi.x, y = v + cloud.roi.y;
      if (!mask.at<uint8_t>(v, u) || shot.view_id.at<uint8_t>(y, x) != 0 ||
          shot.object_id.at<uint8_t>(y, x) != object_id)
        continue;
      ++e.region;
      if (!cloud.valid(u, v)) continue;
      e.matched += cloud.pairs.at<uint8_t>(v, u) > 0;
      const cv::Vec3f p = cloud.xyz.at<cv::Vec3f>(v, u);
      const double d = signed_distance(cv::Vec3d(p[0], p[1], p[2]));
      abs_err.push_back(std::abs(d));
      sum += d, sum2 += d * d;
    }
  e.valid = static_cast<int>(abs_err.size());
  e.coverage = e.region ? double(e.valid) / e.region : 0;
  if (e.valid) e.rms_all_mm = std::sqrt(sum2 / e.valid), e.bias_mm = sum / e.valid;
  std::sort(abs_err.begin(), abs_err.end());
  const size_t n95 = static_cast<size_t>(std::ceil(0.95 * e.region));
  if (n95 > abs_err.size() || n95 == 0) {
    e.rms_best95_mm = std::numeric_limits<double>::infinity();
  } else {
    double s2 = 0;
    for (size_t i = 0; i < n95; ++i) s2 += abs_err[i] * abs_err[i];
    e.rms_best95_mm = std::sqrt(s2 / static_cast<double>(n95));
  }
  if (!abs_err.empty())
    e.p99_abs_mm = abs_err[std::min(abs_err.size() - 1, static_cast<size_t>(0.99 * abs_err.size()))];
  return e;
}

namespace {

cv::Vec3d vec(const nlohmann::json& a) {
  return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

double angleToLineOfSightDeg(const cv::Vec3d& normal, const cv::Vec3d& p) {
  return std::acos(std::min(1.0, std::abs(normal.dot(p)) / (cv::norm(normal) * cv::norm(p)))) * 180 / CV_PI;
}

}  // namespace

std::function<double(const cv::Vec3d&)> trueSurfaceDistance(const nlohmann::json& t) {
  if (t.contains("plane")) {
    const cv::Vec3d n = vec(t["plane"]["n"]);
    const double d = t["plane"]["d"].get<double>();
    return [n, d](const cv::Vec3d& p) { return n.dot(p) - d; };
  }
  const cv::Vec3d a = vec(t["axis_dir"]), c = vec(t["axis_point"]);
  const double radius = 0.5 * t["diameter_mm"].get<double>();
  return [a, c, radius](const cv::Vec3d& p) {
    const cv::Vec3d w = p - c;
    return radius - cv::norm(w - w.dot(a) * a);
  };
}

std::function<double(const cv::Vec3d&)> trueSurfaceSlopeDeg(const nlohmann::json& t) {
  if (t.contains("plane")) {
    const cv::Vec3d n = vec(t["plane"]["n"]);
    return [n](const cv::Vec3d& p) { return angleToLineOfSightDeg(n, p); };
  }
  const cv::Vec3d a = vec(t["axis_dir"]), c = vec(t["axis_point"]);
  return [a, c](const cv::Vec3d& p) {
    const cv::Vec3d w = p - c;
    return angleToLineOfSightDeg(w - w.dot(a) * a, p);
  };
}

}  // namespace mvhsi::testing
