// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/surface_snapshot.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mvhsi::oximetry {

namespace {

const cv::Vec3b kBackground(255, 255, 255);
constexpr double kAmbient = 0.3;  // the share of light a surface seen edge-on keeps, so it stays legible

cv::Matx33d turn(double tilt_deg) {
  const double a = tilt_deg * CV_PI / 180, c = std::cos(a), s = std::sin(a);
  return {1, 0, 0, 0, c, -s, 0, s, c};
}

bool finite(const cv::Vec3f& p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

// Picture coordinates of a vertex: x, y in pixels and depth in the same units (larger is farther), so the
// projected triangle's normal is its turned normal.
cv::Vec3d project(const cv::Matx33d& r, const SnapshotView& v, const cv::Vec3f& p) {
  const cv::Vec3d q = r * cv::Vec3d(p);
  return {v.width_px / 2.0 + v.px_per_mm * (q[0] - v.centre_mm[0]),
          v.height_px / 2.0 + v.px_per_mm * (q[1] - v.centre_mm[1]), v.px_per_mm * q[2]};
}

struct Target {
  cv::Mat colour;  // CV_8UC3
  cv::Mat depth;   // CV_64FC1, +inf where nothing was drawn
};

cv::Vec3b shaded(float sto2, double shade) {
  const cv::Vec3b c = sto2Colour(sto2);
  return {cv::saturate_cast<uint8_t>(c[0] * shade), cv::saturate_cast<uint8_t>(c[1] * shade),
          cv::saturate_cast<uint8_t>(c[2] * shade)};
}

// Fills the pixel centres inside the triangle (inclusive edges, so adjacent triangles leave no gaps) where
// it is nearer than what is there.
void rasterise(Target& t, const cv::Vec3d (&p)[3], const float (&value)[3], double shade) {
  const double area = (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
  if (std::abs(area) < 1e-12) return;
  const int x0 = std::max(0, int(std::ceil(std::min({p[0][0], p[1][0], p[2][0]}))));
  const int x1 = std::min(t.colour.cols - 1, int(std::floor(std::max({p[0][0], p[1][0], p[2][0]}))));
  const int y0 = std::max(0, int(std::ceil(std::min({p[0][1], p[1][1], p[2][1]}))));
  const int y1 = std::min(t.colour.rows - 1, int(std::floor(std::max({p[0][1], p[1][1], p[2][1]}))));
  const bool all = std::isfinite(value[0]) && std::isfinite(value[1]) && std::isfinite(value[2]);
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      double w[3];
      for (int k = 0; k < 3; ++k) {
        const cv::Vec3d& a = p[(k + 1) % 3];
        const cv::Vec3d& b = p[(k + 2) % 3];
        w[k] = ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])) / area;
      }
      if (w[0] < -1e-9 || w[1] < -1e-9 || w[2] < -1e-9) continue;
      const double z = w[0] * p[0][2] + w[1] * p[1][2] + w[2] * p[2][2];
      double& zb = t.depth.at<double>(y, x);
      if (z >= zb) continue;
      zb = z;
      const int near = int(std::max_element(w, w + 3) - w);
      const float v = all ? float(w[0] * value[0] + w[1] * value[1] + w[2] * value[2]) : value[near];
      t.colour.at<cv::Vec3b>(y, x) = shaded(v, shade);
    }
}

}  // namespace

SnapshotView fitSnapshotView(const std::vector<cv::Vec3f>& vertices, int width_px, int height_px,
                             double tilt_deg) {
  SnapshotView v;
  v.width_px = width_px;
  v.height_px = height_px;
  v.tilt_deg = tilt_deg;
  const cv::Matx33d r = turn(tilt_deg);
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  for (const cv::Vec3f& p : vertices) {
    if (!finite(p)) continue;
    const cv::Vec3d q = r * cv::Vec3d(p);
    for (int k = 0; k < 2; ++k) lo[k] = std::min(lo[k], q[k]), hi[k] = std::max(hi[k], q[k]);
  }
  if (!(lo[0] <= hi[0])) return v;  // nothing finite: an empty picture
  v.centre_mm = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2};
  const double span_x = std::max(hi[0] - lo[0], 1e-6), span_y = std::max(hi[1] - lo[1], 1e-6);
  v.px_per_mm = 0.9 * std::min(width_px / span_x, height_px / span_y);
  return v;
}

cv::Mat renderSurface(const std::vector<cv::Vec3f>& vertices, const std::vector<cv::Vec3i>& faces,
                      const std::vector<float>& sto2, const SnapshotView& view) {
  Target t{
      cv::Mat(view.height_px, view.width_px, CV_8UC3, cv::Scalar(kBackground)),
      cv::Mat(view.height_px, view.width_px, CV_64FC1, cv::Scalar(std::numeric_limits<double>::infinity()))};
  const cv::Matx33d r = turn(view.tilt_deg);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int n = int(vertices.size());
  for (const cv::Vec3i& f : faces) {
    if (f[0] < 0 || f[1] < 0 || f[2] < 0 || f[0] >= n || f[1] >= n || f[2] >= n) continue;
    cv::Vec3d p[3];
    float value[3];
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const size_t i = size_t(f[k]);
      ok = ok && finite(vertices[i]);
      p[k] = project(r, view, vertices[i]);
      value[k] = i < sto2.size() ? sto2[i] : nan;
    }
    if (!ok) continue;
    const cv::Vec3d nrm = (p[1] - p[0]).cross(p[2] - p[0]);
    const double len = cv::norm(nrm);
    if (!(len > 0)) continue;
    rasterise(t, p, value, kAmbient + (1 - kAmbient) * std::abs(nrm[2]) / len);
  }
  return t.colour;
}

cv::Mat surfaceSnapshot(const std::vector<cv::Vec3f>& vertices, const std::vector<cv::Vec3i>& faces,
                        const std::vector<float>& values, const SnapshotView& view, const std::string& title,
                        const ColourScale& scale) {
  return withTitle(withColourBar(renderSurface(vertices, faces, values, view), true, scale), title);
}

}  // namespace mvhsi::oximetry
