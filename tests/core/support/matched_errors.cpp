// SPDX-License-Identifier: Apache-2.0
#include "tests/core/support/matched_errors.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tests/core/support/truth_errors.h"

namespace mvhsi::testing {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Unit normals of the truth point map, towards the camera, from central differences over ±2 px (±1 px where
// the wider step leaves the target); NaN where neither fits.
cv::Mat truthNormals(const SimShot& shot, const cv::Mat& target) {
  const cv::Mat& P = shot.point;
  cv::Mat normals(P.size(), CV_32FC3, cv::Scalar::all(kNaN));
  const auto ok = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < P.cols && y < P.rows && target.at<uint8_t>(y, x) &&
           std::isfinite(P.at<cv::Vec3f>(y, x)[0]);
  };
  cv::parallel_for_(cv::Range(0, P.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < P.cols; ++x) {
        if (!ok(x, y)) continue;
        for (int r : {2, 1}) {
          if (!ok(x - r, y) || !ok(x + r, y) || !ok(x, y - r) || !ok(x, y + r)) continue;
          const cv::Vec3f du = P.at<cv::Vec3f>(y, x + r) - P.at<cv::Vec3f>(y, x - r);
          const cv::Vec3f dv = P.at<cv::Vec3f>(y + r, x) - P.at<cv::Vec3f>(y - r, x);
          cv::Vec3f n = du.cross(dv);
          const float len = static_cast<float>(cv::norm(n));
          if (!(len > 0)) continue;
          n /= len;
          if (n.dot(P.at<cv::Vec3f>(y, x)) > 0) n = -n;
          normals.at<cv::Vec3f>(y, x) = n;
          break;
        }
      }
  });
  return normals;
}

}  // namespace

TruthSurface truthSurface(const views::Rig& rig, const SimShot& shot) {
  TruthSurface t;
  const int object_id = shot.truth["object_id"].get<int>();
  const cv::Rect roi = rig.layout.roi[0];
  const cv::Mat centre_mask = rig.layout.viewMask(views::View::kCentre);
  const cv::Mat target = (shot.view_id == 0) & (shot.object_id == object_id);
  t.region = cv::Mat::zeros(roi.size(), CV_8U);
  t.slope_deg = cv::Mat(roi.size(), CV_32F, cv::Scalar(kNaN));
  const bool analytic = shot.truth.contains("plane") || shot.truth.contains("diameter_mm");
  const cv::Mat normals = analytic ? cv::Mat() : truthNormals(shot, target);
  const auto slope = analytic ? trueSurfaceSlopeDeg(shot.truth) : nullptr;
  for (int v = 0; v < roi.height; ++v)
    for (int u = 0; u < roi.width; ++u) {
      const int x = u + roi.x, y = v + roi.y;
      if (!centre_mask.at<uint8_t>(v, u) || !target.at<uint8_t>(y, x)) continue;
      const cv::Vec3f p = shot.point.at<cv::Vec3f>(y, x);
      if (!std::isfinite(p[0])) continue;
      if (analytic) {
        t.slope_deg.at<float>(v, u) = static_cast<float>(slope(cv::Vec3d(p[0], p[1], p[2])));
      } else {
        const cv::Vec3f n = normals.at<cv::Vec3f>(y, x);
        if (!std::isfinite(n[0])) continue;
        t.slope_deg.at<float>(v, u) = static_cast<float>(
            std::acos(std::min(1.0, std::abs(double(n.dot(p))) / cv::norm(p))) * 180 / CV_PI);
      }
      t.region.at<uint8_t>(v, u) = 255;
    }
  if (analytic) {
    const auto d = trueSurfaceDistance(shot.truth);
    t.distance = [d](const cv::Vec3d& p, int, int) { return d(p); };
  } else {
    const cv::Mat point = shot.point;
    t.distance = [point, normals, roi](const cv::Vec3d& p, int u, int v) {
      const cv::Vec3f q = point.at<cv::Vec3f>(v + roi.y, u + roi.x);
      const cv::Vec3f n = normals.at<cv::Vec3f>(v + roi.y, u + roi.x);
      // n faces the camera: behind the surface is along −n.
      return -(p - cv::Vec3d(q[0], q[1], q[2])).dot(cv::Vec3d(n[0], n[1], n[2]));
    };
  }
  return t;
}

ErrorSummary summarise(std::vector<double> e) {
  ErrorSummary s;
  s.n = static_cast<int>(e.size());
  if (e.empty()) return s;
  std::sort(e.begin(), e.end());
  double s2 = 0;
  for (double x : e) s2 += x * x, s.over_0p1 += x > 0.1, s.over_0p5 += x > 0.5;
  const auto at = [&](double q) { return e[std::min(e.size() - 1, static_cast<size_t>(q * e.size()))]; };
  s.rms_mm = std::sqrt(s2 / s.n);
  s.p50_mm = at(0.50), s.p90_mm = at(0.90), s.p99_mm = at(0.99), s.max_mm = e.back();
  return s;
}

ProvenanceErrors provenanceErrors(const recon::PointCloud& cloud, const TruthSurface& truth,
                                  const cv::Mat& select) {
  ProvenanceErrors out;
  std::vector<double> matched, filled;
  std::array<std::vector<double>, 5> by_pairs;
  for (int v = 0; v < cloud.size().height; ++v)
    for (int u = 0; u < cloud.size().width; ++u) {
      if (!truth.region.at<uint8_t>(v, u) || (!select.empty() && !select.at<uint8_t>(v, u))) continue;
      ++out.region;
      if (!cloud.valid(u, v)) continue;
      const cv::Vec3f p = cloud.xyz.at<cv::Vec3f>(v, u);
      const double e = std::abs(truth.distance(cv::Vec3d(p[0], p[1], p[2]), u, v));
      const int pairs = cloud.pairs.at<uint8_t>(v, u);
      if (pairs > 0) {
        matched.push_back(e);
        by_pairs[static_cast<size_t>(std::min(pairs, 4))].push_back(e);
      } else {
        filled.push_back(e);
      }
    }
  out.matched = static_cast<int>(matched.size());
  out.filled = static_cast<int>(filled.size());
  out.matched_err = summarise(std::move(matched));
  out.filled_err = summarise(std::move(filled));
  for (size_t k = 0; k < by_pairs.size(); ++k) out.by_pairs[k] = summarise(std::move(by_pairs[k]));
  return out;
}

}  // namespace mvhsi::testing
