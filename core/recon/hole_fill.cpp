// SPDX-License-Identifier: Apache-2.0
#include "core/recon/hole_fill.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/recon/local_surface.h"
#include "core/recon/mask_counts.h"

namespace mvhsi::recon {
namespace {

constexpr int kTile = 16;      // hole pixels are filled tile by tile, each tile from one fit
constexpr int kMinRadius = 6;  // smallest fitting window (px) tried where the full one does not fit

}  // namespace

int removeSpeckles(PointCloud* c, int max_area_px, double max_step_mm, double max_slope_deg) {
  if (max_area_px <= 0 || c->xyz.empty()) return 0;
  const int W = c->xyz.cols, H = c->xyz.rows;
  const cv::Mat matched = c->pairs > 0;
  const auto z = [&](int u, int v) { return c->xyz.at<cv::Vec3f>(v, u)[2]; };
  // A pixel's share of an island's surface area: 1/cos θ on a surface at θ to the line of sight (the cloud's
  // normal from its matched neighbours ±1 px), θ counted up to max_slope_deg; 1 where unknown.
  const double min_cos = max_slope_deg > 0 ? std::cos(max_slope_deg * CV_PI / 180) : 1.0;
  const auto areaWeight = [&](int u, int v) {
    if (min_cos >= 1 || u < 1 || v < 1 || u + 1 >= W || v + 1 >= H) return 1.0;
    if (!matched.at<uint8_t>(v, u - 1) || !matched.at<uint8_t>(v, u + 1) || !matched.at<uint8_t>(v - 1, u) ||
        !matched.at<uint8_t>(v + 1, u))
      return 1.0;
    const auto P = [&](int x, int y) { return cv::Vec3d(c->xyz.at<cv::Vec3f>(y, x)); };
    const cv::Vec3d n = (P(u + 1, v) - P(u - 1, v)).cross(P(u, v + 1) - P(u, v - 1));
    const double len = cv::norm(n) * cv::norm(P(u, v));
    if (!(len > 0)) return 1.0;
    return 1.0 / std::max(min_cos, std::abs(n.dot(P(u, v))) / len);
  };
  // Islands: 4-connected matched pixels whose depths step by at most max_step_mm.
  cv::Mat label(H, W, CV_32S, cv::Scalar(-1));
  cv::Mat removed = cv::Mat::zeros(H, W, CV_8U);
  std::vector<cv::Point> stack, island;
  int next = 0;
  for (int v0 = 0; v0 < H; ++v0)
    for (int u0 = 0; u0 < W; ++u0) {
      if (!matched.at<uint8_t>(v0, u0) || label.at<int>(v0, u0) >= 0) continue;
      island.clear();
      stack.assign(1, cv::Point(u0, v0));
      label.at<int>(v0, u0) = next;
      double area = 0;
      while (!stack.empty()) {
        const cv::Point p = stack.back();
        stack.pop_back();
        island.push_back(p);
        area += areaWeight(p.x, p.y);
        for (const auto& [du, dv] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
          const int u = p.x + du, v = p.y + dv;
          if (u < 0 || v < 0 || u >= W || v >= H || !matched.at<uint8_t>(v, u) || label.at<int>(v, u) >= 0)
            continue;
          if (std::abs(z(u, v) - z(p.x, p.y)) > max_step_mm) continue;
          label.at<int>(v, u) = next;
          stack.emplace_back(u, v);
        }
      }
      ++next;
      if (area <= max_area_px)
        for (const cv::Point& p : island) removed.at<uint8_t>(p.y, p.x) = 255;
    }
  const int n = cv::countNonZero(removed);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c->xyz.setTo(cv::Scalar(nan, nan, nan), removed);
  c->pairs.setTo(0, removed);
  c->confidence.setTo(0, removed);
  c->spread_mm.setTo(nan, removed);
  return n;
}

int removeMatchesAtDepthJumps(PointCloud* c, int radius_px, double max_step_px, double focal_px) {
  if (radius_px <= 0 || !(focal_px > 0) || c->xyz.empty()) return 0;
  const int W = c->xyz.cols, H = c->xyz.rows;
  cv::Mat points = c->pairs > 0;
  if (!c->filled.empty()) points |= c->filled;
  cv::Mat jump = cv::Mat::zeros(H, W, CV_8U);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      if (!points.at<uint8_t>(v, u)) continue;
      const float z = c->xyz.at<cv::Vec3f>(v, u)[2];
      const double limit = max_step_px * z / focal_px;
      for (const auto& [du, dv] : {std::pair{1, 0}, std::pair{0, 1}}) {
        if (u + du >= W || v + dv >= H || !points.at<uint8_t>(v + dv, u + du)) continue;
        if (std::abs(c->xyz.at<cv::Vec3f>(v + dv, u + du)[2] - z) > limit)
          jump.at<uint8_t>(v, u) = jump.at<uint8_t>(v + dv, u + du) = 255;
      }
    }
  cv::dilate(jump, jump,
             cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius_px + 1, 2 * radius_px + 1)));
  const cv::Mat removed = jump & points;
  const int n = cv::countNonZero(removed);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c->xyz.setTo(cv::Scalar(nan, nan, nan), removed);
  c->pairs.setTo(0, removed);
  if (!c->filled.empty()) c->filled.setTo(0, removed);
  c->confidence.setTo(0, removed);
  c->spread_mm.setTo(nan, removed);
  return n;
}

int removeMatchesAtSilhouettes(PointCloud* c, int radius_px, double max_slope_deg) {
  if (radius_px <= 0 || c->xyz.empty()) return 0;
  const int W = c->xyz.cols, H = c->xyz.rows, h = radius_px;
  const cv::Mat matched = c->pairs > 0;
  const MaskCounts counts(matched);  // matched points in clipped rectangles
  const int quarter = h * (2 * h + 1) / 4;
  const double max_cos = std::cos(max_slope_deg * CV_PI / 180);
  const auto point = [&](int u, int v) { return cv::Vec3d(c->xyz.at<cv::Vec3f>(v, u)); };
  const auto steep = [&](int u, int v) {
    for (int s : {2, 1}) {
      if (u - s < 0 || v - s < 0 || u + s >= W || v + s >= H) continue;
      if (!matched.at<uint8_t>(v, u - s) || !matched.at<uint8_t>(v, u + s) ||
          !matched.at<uint8_t>(v - s, u) || !matched.at<uint8_t>(v + s, u))
        continue;
      const cv::Vec3d n = (point(u + s, v) - point(u - s, v)).cross(point(u, v + s) - point(u, v - s));
      const cv::Vec3d p = point(u, v);
      const double len = cv::norm(n) * cv::norm(p);
      return len > 0 && std::abs(n.dot(p)) / len < max_cos;
    }
    return false;
  };
  cv::Mat remove = cv::Mat::zeros(H, W, CV_8U);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v)
      for (int u = 0; u < W; ++u) {
        if (!matched.at<uint8_t>(v, u)) continue;
        const bool open_side = counts.count(u - h, v - h, u - 1, v + h) < quarter ||
                               counts.count(u + 1, v - h, u + h, v + h) < quarter ||
                               counts.count(u - h, v - h, u + h, v - 1) < quarter ||
                               counts.count(u - h, v + 1, u + h, v + h) < quarter;
        if (open_side && steep(u, v)) remove.at<uint8_t>(v, u) = 255;
      }
  });
  const int n = cv::countNonZero(remove);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c->xyz.setTo(cv::Scalar(nan, nan, nan), remove);
  c->pairs.setTo(0, remove);
  c->confidence.setTo(0, remove);
  c->spread_mm.setTo(nan, remove);
  return n;
}

HoleFillStats fillHoles(PointCloud* c, const cv::Mat& rays, const cv::Mat& view_mask, double focal_px,
                        const HoleFillOptions& o) {
  HoleFillStats st;
  if (!(o.max_radius_mm > 0) || !(focal_px > 0) || c->xyz.empty()) return st;
  const int W = c->xyz.cols, H = c->xyz.rows;
  const cv::Mat matched = c->pairs > 0;
  std::vector<float> zs;
  for (int v = 0; v < H; v += 7)
    for (int u = 0; u < W; u += 7)
      if (matched.at<uint8_t>(v, u)) zs.push_back(c->xyz.at<cv::Vec3f>(v, u)[2]);
  if (zs.size() < 16) return st;
  std::nth_element(zs.begin(), zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 2), zs.end());
  const double z_med = zs[zs.size() / 2];
  const int M = std::max(2, static_cast<int>(std::lround(o.max_radius_mm * focal_px / z_med)));
  st.radius_px = M;

  // Surrounded: matched pixels in each quadrant within R of (u, v).
  const MaskCounts counts(matched);
  const auto surrounded = [&](int u, int v, int R) { return counts.surrounded(u, v, R); };
  cv::Mat candidate(H, W, CV_8U, cv::Scalar(0));
  std::atomic<int> candidates{0};
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    int local = 0;
    for (int v = rows.start; v < rows.end; ++v)
      for (int u = 0; u < W; ++u) {
        if (!view_mask.at<uint8_t>(v, u) || matched.at<uint8_t>(v, u)) continue;
        ++local;
        if (surrounded(u, v, M)) candidate.at<uint8_t>(v, u) = 1;
      }
    candidates += local;
  });
  st.candidates = candidates;
  if (c->filled.empty() || c->filled.size() != c->xyz.size()) c->filled = cv::Mat::zeros(H, W, CV_8U);

  // Fits the matched pixels within R of tile [u0, u1) × [v0, v1) and fills its candidates; false when the
  // quadratic does not fit (nothing filled).
  const auto fillTile = [&](int u0, int v0, int u1, int v1, int R, int* local) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const auto fit =
        fitLocalSurface(*c, matched, cv::Rect(u0, v0, u1 - u0, v1 - v0), R, o.normal_rms ? focal_px : 0);
    if (!fit || fit->kept < 0.8 * fit->samples || fit->rms_normal_mm > o.max_rms_mm) return false;
    // The filled depth stays within the depths around it (plus a quarter of their span).
    const double margin = 0.25 * (fit->z_max - fit->z_min) + o.max_rms_mm;
    for (int v = v0; v < v1; ++v)
      for (int u = u0; u < u1; ++u) {
        if (!candidate.at<uint8_t>(v, u) || (R < M && !surrounded(u, v, R))) continue;
        const double z = fit->depthAt(u, v);
        if (!std::isfinite(z)) continue;
        if (z < fit->z_min - margin || z > fit->z_max + margin) continue;
        const cv::Vec2d ray = rays.at<cv::Vec2d>(v, u);
        c->xyz.at<cv::Vec3f>(v, u) =
            cv::Vec3f(static_cast<float>(ray[0] * z), static_cast<float>(ray[1] * z), static_cast<float>(z));
        c->filled.at<uint8_t>(v, u) = 255;
        c->confidence.at<float>(v, u) = 0;
        c->spread_mm.at<float>(v, u) = nan;
        ++*local;
      }
    return true;
  };
  const int tx = (W + kTile - 1) / kTile, ty = (H + kTile - 1) / kTile;
  std::atomic<int> filled{0};
  cv::parallel_for_(cv::Range(0, tx * ty), [&](const cv::Range& range) {
    int local = 0;
    for (int t = range.start; t < range.end; ++t) {
      const int u0 = (t % tx) * kTile, v0 = (t / tx) * kTile;
      const int u1 = std::min(u0 + kTile, W), v1 = std::min(v0 + kTile, H);
      bool any = false;
      for (int v = v0; v < v1 && !any; ++v)
        for (int u = u0; u < u1; ++u)
          if (candidate.at<uint8_t>(v, u)) {
            any = true;
            break;
          }
      if (!any) continue;
      // The largest window whose local quadratic fits; on a steep, strongly curved flank (near an object's
      // limb) a 4 mm quadratic does not fit within max_rms_mm while a smaller one does, so the window
      // shrinks (the hole pixels must then be surrounded within the smaller window too).
      for (int R = M; R >= kMinRadius; R /= 2)
        if (fillTile(u0, v0, u1, v1, R, &local)) break;
    }
    filled += local;
  });
  st.filled = filled;
  return st;
}

}  // namespace mvhsi::recon
