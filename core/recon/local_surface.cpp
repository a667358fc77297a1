// SPDX-License-Identifier: Apache-2.0
#include "core/recon/local_surface.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace mvhsi::recon {
namespace {

// The steepest incidence at which a depth residual is converted to its component along the surface normal:
// beyond it (the silhouette band) the fitted gradient is too uncertain to scale the residual further.
const double kMinIncidenceCos = std::cos(80.0 * CV_PI / 180.0);

struct Sample {
  double x, y, w, z;
  double rx, ry;  // the point's ray (x/z, y/z)
};

// The normal equations of the least-squares fit w ≈ a0 + a1 x + a2 y + a3 x² + a4 xy + a5 y²: the upper
// triangle of BᵀB and Bᵀw over the basis rows b = (1, x, y, x², xy, y²) of the samples, and their count.
struct NormalEquations {
  cv::Matx66d ata = cv::Matx66d::zeros();
  cv::Vec6d atb = cv::Vec6d::all(0);
  int n = 0;

  template <int kSign>
  void add(const Sample& p) {
    const double b[6] = {1, p.x, p.y, p.x * p.x, p.x * p.y, p.y * p.y};
    for (int r = 0; r < 6; ++r) {
      atb[r] += kSign * b[r] * p.w;
      for (int c = r; c < 6; ++c) ata(r, c) += kSign * b[r] * b[c];
    }
    n += kSign;
  }

  bool solve(cv::Vec6d* a) const {
    if (n < 12) return false;
    cv::Matx66d full = ata;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < r; ++c) full(r, c) = full(c, r);
    return cv::solve(full, atb, *a, cv::DECOMP_CHOLESKY);
  }
};

// The value of rank k (0-based, ascending) of `v`, non-negative numbers: what nth_element gives, by a radix
// select on the bit patterns (which order like the values), 11 bits a round, each round keeping only the
// values in the bucket that holds rank k. A few times cheaper than nth_element on a fit's residuals.
double rankOfNonNegative(const std::vector<double>& v, size_t k, std::vector<uint64_t>* scratch) {
  constexpr int kBits = 11;
  std::vector<uint64_t>& keys = *scratch;
  keys.resize(v.size());
  std::memcpy(keys.data(), v.data(), v.size() * sizeof(double));
  size_t n = keys.size();
  for (int shift = 64 - kBits; n > 32 && shift > -kBits; shift -= kBits) {
    const int sh = std::max(shift, 0);
    const uint64_t mask = (uint64_t{1} << (shift > 0 ? kBits : kBits + shift)) - 1;
    uint32_t count[1 << kBits] = {};
    for (size_t i = 0; i < n; ++i) ++count[(keys[i] >> sh) & mask];
    uint64_t digit = 0;
    while (k >= count[digit]) k -= count[digit++];
    size_t m = 0;
    for (size_t i = 0; i < n; ++i)
      if (((keys[i] >> sh) & mask) == digit) keys[m++] = keys[i];
    n = m;
  }
  std::nth_element(keys.begin(), keys.begin() + static_cast<std::ptrdiff_t>(k),
                   keys.begin() + static_cast<std::ptrdiff_t>(n));
  double out;
  std::memcpy(&out, &keys[k], sizeof(double));
  return out;
}

double evalQuadratic(const cv::Vec6d& a, double x, double y) {
  return a[0] + a[1] * x + a[2] * y + a[3] * x * x + a[4] * x * y + a[5] * y * y;
}

// The share of a depth residual at sample p that lies along the fitted surface's normal. With the surface
// point P = z·r, r = (rx, ry, 1), and a pinhole's ∂r/∂u = (1/f, 0, 0), ∂r/∂v = (0, 1/f, 0):
// n ∝ (−z_u, −z_v, z_u·rx + z_v·ry + z/f) and n·r = z/f, so a residual Δz along the ray (length Δz·|r|) is
// Δz·(z/f)/|n| off the surface.
double normalShare(const cv::Vec6d& a, const Sample& p, double scale, double focal_px) {
  const double w_u = (a[1] + 2 * a[3] * p.x + a[4] * p.y) / scale;
  const double w_v = (a[2] + a[4] * p.x + 2 * a[5] * p.y) / scale;
  const double z_u = -w_u * p.z * p.z, z_v = -w_v * p.z * p.z, foot = p.z / focal_px;
  const double n = std::sqrt(z_u * z_u + z_v * z_v + std::pow(z_u * p.rx + z_v * p.ry + foot, 2));
  return n > 0 ? std::clamp(foot / n, kMinIncidenceCos, 1.0) : 1.0;
}

}  // namespace

double LocalSurface::depthAt(double u, double v) const {
  const double w = evalQuadratic(a, (u - uc) / scale, (v - vc) / scale);
  return w > 0 ? 1.0 / w : std::numeric_limits<double>::quiet_NaN();
}

std::optional<LocalSurface> fitLocalSurface(const PointCloud& c, const cv::Mat& select, const cv::Rect& tile,
                                            int R, double focal_px, int sample_side) {
  thread_local std::vector<Sample> s;
  thread_local std::vector<char> keep;
  thread_local std::vector<double> res;
  thread_local std::vector<uint64_t> scratch;
  const int W = c.xyz.cols, H = c.xyz.rows;
  const int u0 = tile.x, v0 = tile.y, u1 = tile.x + tile.width, v1 = tile.y + tile.height;
  const int wu0 = std::max(0, u0 - R), wu1 = std::min(W, u1 + R), wv0 = std::max(0, v0 - R),
            wv1 = std::min(H, v1 + R);
  const int stride = std::max(1, std::max(wu1 - wu0, wv1 - wv0) / std::max(1, sample_side));
  LocalSurface f;
  f.uc = 0.5 * (u0 + u1 - 1), f.vc = 0.5 * (v0 + v1 - 1), f.scale = R;
  s.clear();
  double zmin = 1e300, zmax = -1e300;
  for (int v = wv0; v < wv1; v += stride)
    for (int u = wu0; u < wu1; u += stride) {
      if (!select.at<uint8_t>(v, u)) continue;
      const cv::Vec3f P = c.xyz.at<cv::Vec3f>(v, u);
      const double z = P[2];
      if (!(z > 0)) continue;
      s.push_back({(u - f.uc) / f.scale, (v - f.vc) / f.scale, 1.0 / z, z, P[0] / z, P[1] / z});
      zmin = std::min(zmin, z), zmax = std::max(zmax, z);
    }
  if (s.size() < 30) return std::nullopt;
  keep.assign(s.size(), 1);
  // The trimmed fits subtract the few trimmed samples from the equations of all of them instead of summing
  // the kept ones again (a third of the work; the same equations to rounding).
  NormalEquations all;
  for (const Sample& p : s) all.add<1>(p);
  if (!all.solve(&f.a)) return std::nullopt;
  // Residuals in mm of depth (dz = −z²·dw); trim at 3 robust σ and refit, twice.
  size_t kept = s.size();
  bool ok = true;
  for (int round = 0; round < 2 && ok; ++round) {
    res.resize(s.size());
    for (size_t i = 0; i < s.size(); ++i)
      res[i] = std::abs(evalQuadratic(f.a, s[i].x, s[i].y) - s[i].w) * s[i].z * s[i].z;
    const double median = rankOfNonNegative(res, res.size() / 2, &scratch);
    const double limit = std::max(3.0 * 1.4826 * median, 1e-4);
    NormalEquations trimmed = all;
    kept = 0;
    for (size_t i = 0; i < s.size(); ++i) {
      keep[i] = res[i] <= limit;
      if (keep[i])
        ++kept;
      else
        trimmed.add<-1>(s[i]);
    }
    ok = trimmed.solve(&f.a);
  }
  if (!ok) return std::nullopt;
  double ss = 0, ss_normal = 0;
  for (size_t i = 0; i < s.size(); ++i)
    if (keep[i]) {
      const double r = (evalQuadratic(f.a, s[i].x, s[i].y) - s[i].w) * s[i].z * s[i].z;
      const double r_normal = focal_px > 0 ? r * normalShare(f.a, s[i], f.scale, focal_px) : r;
      ss += r * r, ss_normal += r_normal * r_normal;
    }
  double mx = 0, my = 0, sxx = 0, sxy = 0, syy = 0;
  for (const Sample& p : s) mx += p.x, my += p.y;
  mx /= static_cast<double>(s.size()), my /= static_cast<double>(s.size());
  for (const Sample& p : s)
    sxx += (p.x - mx) * (p.x - mx), sxy += (p.x - mx) * (p.y - my), syy += (p.y - my) * (p.y - my);
  sxx /= static_cast<double>(s.size()), sxy /= static_cast<double>(s.size()),
      syy /= static_cast<double>(s.size());
  const double smaller = 0.5 * (sxx + syy) - std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  f.narrow_extent_px = std::sqrt(std::max(0.0, smaller)) * f.scale;
  f.samples = static_cast<int>(s.size());
  f.kept = static_cast<int>(kept);
  f.rms_mm = std::sqrt(ss / static_cast<double>(kept));
  f.rms_normal_mm = std::sqrt(ss_normal / static_cast<double>(kept));
  f.z_min = zmin, f.z_max = zmax;
  return f;
}

}  // namespace mvhsi::recon
