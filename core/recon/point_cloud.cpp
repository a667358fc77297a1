// SPDX-License-Identifier: Apache-2.0
#include "core/recon/point_cloud.h"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace mvhsi::recon {

int PointCloud::validCount() const {
  if (pairs.empty()) return 0;
  if (filled.empty()) return cv::countNonZero(pairs);
  return cv::countNonZero((pairs > 0) | filled);
}

int PointCloud::matchedCount() const { return pairs.empty() ? 0 : cv::countNonZero(pairs); }

int PointCloud::filledCount() const { return filled.empty() ? 0 : cv::countNonZero(filled); }

cv::Mat PointCloud::surfaceQuality() const {
  cv::Mat q(pairs.size(), CV_8U, cv::Scalar(kNoPoint));
  if (pairs.empty()) return q;
  // Matched: 1 + the number of agreeing pairs (kOnePair = 2, kTwoPairs = 3, …).
  cv::add(pairs, cv::Scalar(1), q, pairs > 0);
  if (!filled.empty()) q.setTo(kFilled, filled);
  return q;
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
  for (const char* reserved :
       {"confidence", "spread_mm", "pairs", "filled", "surface_quality", "u_px", "v_px"})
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

PointShares pointShares(const PointCloud& c, const cv::Mat& region) {
  PointShares s;
  s.pixels = cv::countNonZero(region);
  if (s.pixels == 0 || c.pairs.empty()) return s;
  const double n = s.pixels;
  s.matched = cv::countNonZero(region & (c.pairs > 0)) / n;
  s.single_pair = cv::countNonZero(region & (c.pairs == 1)) / n;
  if (!c.filled.empty()) s.filled = cv::countNonZero(region & c.filled) / n;
  return s;
}

cv::Mat targetRegion(const PointCloud& c, const cv::Mat& view_mask) {
  cv::Mat target = cv::Mat::zeros(view_mask.size(), CV_8U);
  if (c.pairs.empty()) return target;
  cv::Mat points = c.pairs > 0;
  if (!c.filled.empty()) points |= c.filled;
  points &= view_mask;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(points, labels, stats, centroids, 8, CV_32S);
  int largest = 0;
  for (int k = 1; k < n; ++k)
    if (largest == 0 || stats.at<int>(k, cv::CC_STAT_AREA) > stats.at<int>(largest, cv::CC_STAT_AREA))
      largest = k;
  if (largest == 0) return target;
  target = labels == largest;
  // Holes: the components of the rest that touch neither the grid's border nor a pixel outside the view.
  const cv::Mat rest = ~target;
  const int m = cv::connectedComponents(rest, labels, 4, CV_32S);
  std::vector<char> open(static_cast<size_t>(m), 0);
  for (int v = 0; v < labels.rows; ++v)
    for (int u = 0; u < labels.cols; ++u) {
      const int l = labels.at<int>(v, u);
      if (l > 0 &&
          (u == 0 || v == 0 || u + 1 == labels.cols || v + 1 == labels.rows || !view_mask.at<uint8_t>(v, u)))
        open[static_cast<size_t>(l)] = 1;
    }
  for (int v = 0; v < labels.rows; ++v)
    for (int u = 0; u < labels.cols; ++u) {
      const int l = labels.at<int>(v, u);
      if (l > 0 && !open[static_cast<size_t>(l)]) target.at<uint8_t>(v, u) = 255;
    }
  return target;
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
  std::vector<float> conf, spread, npairs, fill, quality, us, vs;
  const cv::Mat q = c.surfaceQuality();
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
      fill.push_back(q.at<uint8_t>(v, u) == kFilled ? 1.f : 0.f);
      quality.push_back(q.at<uint8_t>(v, u));
      us.push_back(static_cast<float>(u));
      vs.push_back(static_cast<float>(v));
      for (size_t k = 0; k < c.layers.size(); ++k) extra[k].push_back(c.layers[k].second.at<float>(v, u));
    }
  d.properties.push_back({"confidence", std::move(conf)});
  d.properties.push_back({"spread_mm", std::move(spread)});
  d.properties.push_back({"pairs", std::move(npairs), io::PlyType::kUInt8});
  d.properties.push_back({"filled", std::move(fill), io::PlyType::kUInt8});
  d.properties.push_back({"surface_quality", std::move(quality), io::PlyType::kUInt8});
  d.properties.push_back({"u_px", std::move(us), io::PlyType::kUInt16});
  d.properties.push_back({"v_px", std::move(vs), io::PlyType::kUInt16});
  for (size_t k = 0; k < c.layers.size(); ++k)
    d.properties.push_back({c.layers[k].first, std::move(extra[k])});
  d.comments.push_back("mvhsi organised point cloud, mm, centre camera frame");
  d.comments.push_back(
      fmt::format("centre view roi {} {} {} {}", c.roi.x, c.roi.y, c.roi.width, c.roi.height));
  return d;
}

}  // namespace mvhsi::recon
