// SPDX-License-Identifier: Apache-2.0
#include "core/recon/point_cloud.h"

#include <cmath>
#include <limits>

namespace mvhsi::recon {

int PointCloud::validCount() const {
  if (pairs.empty()) return 0;
  if (filled.empty()) return cv::countNonZero(pairs);
  return cv::countNonZero((pairs > 0) | filled);
}

cv::Mat PointCloud::depthMm() const {
  cv::Mat z(xyz.size(), CV_32F);
  cv::extractChannel(xyz, z, 2);
  return z;
}

Status PointCloud::setLayer(std::string name, const cv::Mat& values) {
  if (values.type() != CV_32F || values.size() != xyz.size())
    return absl::InvalidArgumentError(
        fmt::format("point cloud layer '{}' must be CV_32F of {}×{}", name, xyz.cols, xyz.rows));
  io::PlyData probe;
  probe.positions.resize(1);
  if (Status s = probe.setProperty(name, {0.f}); !s.ok()) return s;
  for (const char* reserved : {"confidence", "spread_mm", "pairs", "filled", "u_px", "v_px"})
    if (name == reserved)
      return absl::InvalidArgumentError(fmt::format("point cloud layer name '{}' is reserved", name));
  for (auto& [n, m] : layers)
    if (n == name) {
      m = values.clone();
      return OkStatus();
    }
  layers.emplace_back(std::move(name), values.clone());
  return OkStatus();
}

const cv::Mat* PointCloud::layer(std::string_view name) const {
  for (const auto& [n, m] : layers)
    if (n == name) return &m;
  return nullptr;
}

void computeNormals(PointCloud* c, int r) {
  const int W = c->xyz.cols, H = c->xyz.rows;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c->normals.create(H, W, CV_32FC3);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v)
      for (int u = 0; u < W; ++u) {
        cv::Vec3f& out = c->normals.at<cv::Vec3f>(v, u);
        out = cv::Vec3f(nan, nan, nan);
        if (!c->valid(u, v)) continue;
        // Widest valid symmetric-or-one-sided differences within the radius.
        auto pick = [&](int du, int dv, cv::Vec3f* d) {
          for (int k = r; k >= 1; --k) {
            const int u1 = u + k * du, v1 = v + k * dv, u0 = u - k * du, v0 = v - k * dv;
            const bool a = u1 >= 0 && u1 < W && v1 >= 0 && v1 < H && c->valid(u1, v1);
            const bool b = u0 >= 0 && u0 < W && v0 >= 0 && v0 < H && c->valid(u0, v0);
            if (a && b) return *d = c->xyz.at<cv::Vec3f>(v1, u1) - c->xyz.at<cv::Vec3f>(v0, u0), true;
            if (a) return *d = c->xyz.at<cv::Vec3f>(v1, u1) - c->xyz.at<cv::Vec3f>(v, u), true;
            if (b) return *d = c->xyz.at<cv::Vec3f>(v, u) - c->xyz.at<cv::Vec3f>(v0, u0), true;
          }
          return false;
        };
        cv::Vec3f du, dv;
        if (!pick(1, 0, &du) || !pick(0, 1, &dv)) continue;
        cv::Vec3f n = du.cross(dv);
        const float len = static_cast<float>(cv::norm(n));
        if (!(len > 0)) continue;
        n /= len;
        if (n.dot(c->xyz.at<cv::Vec3f>(v, u)) > 0) n = -n;
        out = n;
      }
  });
}

io::PlyData cloudToPly(const PointCloud& c) {
  io::PlyData d;
  std::vector<float> conf, spread, npairs, fill, us, vs;
  const bool has_filled = !c.filled.empty();
  std::vector<std::vector<float>> extra(c.layers.size());
  const bool has_normals = !c.normals.empty();
  const bool has_colour = !c.colour.empty();
  for (int v = 0; v < c.xyz.rows; ++v)
    for (int u = 0; u < c.xyz.cols; ++u) {
      if (!c.valid(u, v)) continue;
      d.positions.push_back(c.xyz.at<cv::Vec3f>(v, u));
      if (has_normals) d.normals.push_back(c.normals.at<cv::Vec3f>(v, u));
      if (has_colour) d.colors.push_back(c.colour.at<cv::Vec3b>(v, u));
      conf.push_back(c.confidence.at<float>(v, u));
      spread.push_back(c.spread_mm.at<float>(v, u));
      npairs.push_back(c.pairs.at<uint8_t>(v, u));
      if (has_filled) fill.push_back(c.filled.at<uint8_t>(v, u) ? 1.f : 0.f);
      us.push_back(static_cast<float>(u));
      vs.push_back(static_cast<float>(v));
      for (size_t k = 0; k < c.layers.size(); ++k) extra[k].push_back(c.layers[k].second.at<float>(v, u));
    }
  d.properties.push_back({"confidence", std::move(conf)});
  d.properties.push_back({"spread_mm", std::move(spread)});
  d.properties.push_back({"pairs", std::move(npairs)});
  if (has_filled) d.properties.push_back({"filled", std::move(fill)});
  d.properties.push_back({"u_px", std::move(us)});
  d.properties.push_back({"v_px", std::move(vs)});
  for (size_t k = 0; k < c.layers.size(); ++k)
    d.properties.push_back({c.layers[k].first, std::move(extra[k])});
  d.comments.push_back("mvhsi organised point cloud, mm, centre camera frame");
  d.comments.push_back(
      fmt::format("centre view roi {} {} {} {}", c.roi.x, c.roi.y, c.roi.width, c.roi.height));
  return d;
}

}  // namespace mvhsi::recon
