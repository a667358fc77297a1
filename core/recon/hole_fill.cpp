// SPDX-License-Identifier: Apache-2.0
#include "core/recon/hole_fill.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace mvhsi::recon {
namespace {

constexpr int kTile = 16;      // hole pixels are filled tile by tile, each tile from one fit
constexpr int kMaxSide = 56;   // samples per window side (stride grows with the window)
constexpr int kMinRadius = 6;  // smallest fitting window (px) tried where the full one does not fit

struct Sample {
  double x, y, w, z;
};

// Least squares w ≈ a0 + a1 x + a2 y + a3 x² + a4 xy + a5 y² over the samples with keep[i].
bool fitQuadratic(const std::vector<Sample>& s, const std::vector<char>& keep, cv::Vec6d* a) {
  cv::Matx66d ata = cv::Matx66d::zeros();
  cv::Vec6d atb = cv::Vec6d::all(0);
  int n = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (!keep[i]) continue;
    const double b[6] = {1, s[i].x, s[i].y, s[i].x * s[i].x, s[i].x * s[i].y, s[i].y * s[i].y};
    for (int r = 0; r < 6; ++r) {
      atb[r] += b[r] * s[i].w;
      for (int c = r; c < 6; ++c) ata(r, c) += b[r] * b[c];
    }
    ++n;
  }
  if (n < 12) return false;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < r; ++c) ata(r, c) = ata(c, r);
  return cv::solve(ata, atb, *a, cv::DECOMP_CHOLESKY);
}

double evalQuadratic(const cv::Vec6d& a, double x, double y) {
  return a[0] + a[1] * x + a[2] * y + a[3] * x * x + a[4] * x * y + a[5] * y * y;
}

}  // namespace

int removeSpeckles(PointCloud* c, int max_area_px, double max_step_mm) {
  if (max_area_px <= 0 || c->xyz.empty()) return 0;
  // filterSpeckles works on 16-bit values: depth in units of 0.01 mm (≤ 327 mm), 0 = no point.
  constexpr double kUnit = 0.01;
  cv::Mat z16(c->xyz.size(), CV_16S, cv::Scalar(0));
  for (int v = 0; v < z16.rows; ++v)
    for (int u = 0; u < z16.cols; ++u) {
      if (!c->pairs.at<uint8_t>(v, u)) continue;
      const double z = c->xyz.at<cv::Vec3f>(v, u)[2] / kUnit;
      if (z > 0 && z < 32767) z16.at<int16_t>(v, u) = static_cast<int16_t>(std::lround(z));
    }
  cv::Mat before = z16 != 0;
  cv::filterSpeckles(z16, 0, max_area_px, std::max(1.0, max_step_mm / kUnit));
  const cv::Mat removed = before & (z16 == 0);
  const int n = cv::countNonZero(removed);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c->xyz.setTo(cv::Scalar(nan, nan, nan), removed);
  c->pairs.setTo(0, removed);
  c->confidence.setTo(0, removed);
  c->spread_mm.setTo(nan, removed);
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

  cv::Mat ii;
  cv::integral(matched / 255, ii, CV_32S);
  auto count = [&](int x0, int y0, int x1, int y1) {  // matched pixels in [x0, x1] × [y0, y1], clipped
    x0 = std::max(x0, 0), y0 = std::max(y0, 0), x1 = std::min(x1, W - 1), y1 = std::min(y1, H - 1);
    if (x0 > x1 || y0 > y1) return 0;
    return ii.at<int>(y1 + 1, x1 + 1) - ii.at<int>(y0, x1 + 1) - ii.at<int>(y1 + 1, x0) + ii.at<int>(y0, x0);
  };
  // Surrounded: matched pixels in each quadrant within R of (u, v) (a few, not a line of noise).
  const auto surrounded = [&](int u, int v, int R) {
    const int need = std::max(4, R * R / 100);
    return count(u - R, v - R, u, v) >= need && count(u, v - R, u + R, v) >= need &&
           count(u - R, v, u, v + R) >= need && count(u, v, u + R, v + R) >= need;
  };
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
    thread_local std::vector<Sample> s;
    thread_local std::vector<char> keep;
    thread_local std::vector<double> res;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const int wu0 = std::max(0, u0 - R), wu1 = std::min(W, u1 + R), wv0 = std::max(0, v0 - R),
              wv1 = std::min(H, v1 + R);
    const int stride = std::max(1, std::max(wu1 - wu0, wv1 - wv0) / kMaxSide);
    const double uc = 0.5 * (u0 + u1 - 1), vc = 0.5 * (v0 + v1 - 1), scale = R;
    s.clear();
    double zmin = 1e300, zmax = -1e300;
    for (int v = wv0; v < wv1; v += stride)
      for (int u = wu0; u < wu1; u += stride) {
        if (!matched.at<uint8_t>(v, u)) continue;
        const double z = c->xyz.at<cv::Vec3f>(v, u)[2];
        if (!(z > 0)) continue;
        s.push_back({(u - uc) / scale, (v - vc) / scale, 1.0 / z, z});
        zmin = std::min(zmin, z), zmax = std::max(zmax, z);
      }
    if (s.size() < 30) return false;
    keep.assign(s.size(), 1);
    cv::Vec6d a;
    if (!fitQuadratic(s, keep, &a)) return false;
    // Residuals in mm of depth (dz = −z²·dw); trim at 3 robust σ and refit, twice.
    size_t kept = s.size();
    bool ok = true;
    for (int round = 0; round < 2 && ok; ++round) {
      res.resize(s.size());
      for (size_t i = 0; i < s.size(); ++i)
        res[i] = std::abs(evalQuadratic(a, s[i].x, s[i].y) - s[i].w) * s[i].z * s[i].z;
      std::vector<double> sorted = res;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                       sorted.end());
      const double limit = std::max(3.0 * 1.4826 * sorted[sorted.size() / 2], 1e-4);
      kept = 0;
      for (size_t i = 0; i < s.size(); ++i) kept += (keep[i] = res[i] <= limit);
      ok = fitQuadratic(s, keep, &a);
    }
    if (!ok || kept < 0.8 * static_cast<double>(s.size())) return false;
    double ss = 0;
    for (size_t i = 0; i < s.size(); ++i)
      if (keep[i]) {
        const double r = (evalQuadratic(a, s[i].x, s[i].y) - s[i].w) * s[i].z * s[i].z;
        ss += r * r;
      }
    if (std::sqrt(ss / static_cast<double>(kept)) > o.max_rms_mm) return false;
    // The filled depth stays within the depths around it (plus a quarter of their span).
    const double margin = 0.25 * (zmax - zmin) + o.max_rms_mm;
    for (int v = v0; v < v1; ++v)
      for (int u = u0; u < u1; ++u) {
        if (!candidate.at<uint8_t>(v, u) || (R < M && !surrounded(u, v, R))) continue;
        const double w = evalQuadratic(a, (u - uc) / scale, (v - vc) / scale);
        if (!(w > 0)) continue;
        const double z = 1.0 / w;
        if (z < zmin - margin || z > zmax + margin) continue;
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
