// SPDX-License-Identifier: Apache-2.0
#include "core/recon/depth_fusion.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace mvhsi::recon {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// m(y, x) of a CV_32F map, NaN outside it.
float valueOrNaN(const cv::Mat& m, int x, int y) {
  return x >= 0 && y >= 0 && x < m.cols && y < m.rows ? m.at<float>(y, x) : kNaN;
}

// A pair's own depth step per pixel around (u, v) (mm, the larger of the two axes; central where both
// neighbours exist, one-sided where one does, 0 where none does).
double depthStepMm(const cv::Mat& depth, int u, int v) {
  const float zc = depth.at<float>(v, u);
  const auto halfStep = [&](float a, float b) {
    if (std::isfinite(a) && std::isfinite(b)) return 0.5 * std::abs(b - a);
    if (std::isfinite(a)) return std::abs(double(zc) - a);
    if (std::isfinite(b)) return std::abs(double(b) - zc);
    return 0.0;
  };
  return std::max(halfStep(valueOrNaN(depth, u - 1, v), valueOrNaN(depth, u + 1, v)),
                  halfStep(valueOrNaN(depth, u, v - 1), valueOrNaN(depth, u, v + 1)));
}

}  // namespace

double pairToleranceMm(const cv::Mat& depth, double mm_per_px_at_1mm, int u, int v, const FusionOptions& o) {
  const double z = depth.at<float>(v, u);
  const double w = z * z * mm_per_px_at_1mm;
  // On a slope a match located a pixel off along the surface is off by the depth step of a pixel: that adds
  // to the disparity pixel's depth (capped: beyond it the gradient is noise).
  return o.slope_tolerance ? w + std::min(depthStepMm(depth, u, v), o.max_slope_factor * w) : w;
}

bool pairSurfaceNormal(const cv::Mat& depth, const cv::Mat& rays, int u, int v, int step, cv::Vec3d* normal) {
  const auto point = [&](int x, int y) {
    const double z = valueOrNaN(depth, x, y);
    const cv::Vec2d r = rays.at<cv::Vec2d>(y, x);
    return cv::Vec3d(r[0] * z, r[1] * z, z);
  };
  const float zl = valueOrNaN(depth, u - step, v), zr = valueOrNaN(depth, u + step, v),
              zu = valueOrNaN(depth, u, v - step), zd = valueOrNaN(depth, u, v + step);
  if (!(std::isfinite(zl) && std::isfinite(zr) && std::isfinite(zu) && std::isfinite(zd))) return false;
  cv::Vec3d n = (point(u + step, v) - point(u - step, v)).cross(point(u, v + step) - point(u, v - step));
  const double len = cv::norm(n);
  if (!(len > 0)) return false;
  n /= len;
  *normal = n.dot(point(u, v)) > 0 ? -n : n;
  return true;
}

void fuseDepths(const std::vector<cv::Mat>& depth, const std::vector<cv::Mat>& score,
                const std::vector<double>& sigma_per_z2, const cv::Mat& rays, const FusionOptions& o,
                PointCloud* cloud, std::vector<int>* used_out, std::vector<int>* offered_out,
                cv::Mat* single_pair) {
  PointCloud& c = *cloud;
  const int P = static_cast<int>(depth.size());
  const cv::Size cs = rays.size();
  c.xyz.create(cs, CV_32FC3);
  c.confidence.create(cs, CV_32F);
  c.spread_mm.create(cs, CV_32F);
  c.pairs.create(cs, CV_8U);
  const int min_pairs = std::max(1, o.min_pairs);
  const bool arbitrate = o.camera_centres.size() == static_cast<size_t>(P) && o.visibility_margin > 0;
  std::vector<std::atomic<int>> used(static_cast<size_t>(P)), offered(static_cast<size_t>(P));
  if (single_pair) *single_pair = cv::Mat::zeros(cs, CV_8U);
  cv::parallel_for_(cv::Range(0, cs.height), [&](const cv::Range& rows) {
    std::vector<int> u_used(static_cast<size_t>(P), 0), u_offered(static_cast<size_t>(P), 0);
    double zk[8], sk[8], tk[8];
    int idx[8];
    for (int v = rows.start; v < rows.end; ++v)
      for (int u = 0; u < cs.width; ++u) {
        int n = 0;
        for (int k = 0; k < P && n < 8; ++k) {
          const cv::Mat& D = depth[static_cast<size_t>(k)];
          const float z = D.at<float>(v, u);
          if (!std::isfinite(z)) continue;
          zk[n] = z;
          sk[n] = score[static_cast<size_t>(k)].at<float>(v, u);
          tk[n] = pairToleranceMm(D, sigma_per_z2[static_cast<size_t>(k)], u, v, o);
          idx[n] = k;
          ++u_offered[static_cast<size_t>(k)];
          ++n;
        }
        c.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(kNaN, kNaN, kNaN);
        c.confidence.at<float>(v, u) = 0;
        c.spread_mm.at<float>(v, u) = kNaN;
        c.pairs.at<uint8_t>(v, u) = 0;
        if (n == 0) continue;
        double tmp[8];
        std::copy(zk, zk + n, tmp);
        std::sort(tmp, tmp + n);
        const double med = n % 2 ? tmp[n / 2] : 0.5 * (tmp[n / 2 - 1] + tmp[n / 2]);
        bool in[8];
        int n_in = 0;
        for (int i = 0; i < n; ++i) {
          // With two estimates the median is their mean: each is within tol/2 of it iff they agree within
          // tol.
          const double limit = (n == 2 ? 0.5 : 1.0) * o.tolerance_px * tk[i];
          in[i] = std::abs(zk[i] - med) <= limit;
          n_in += in[i];
        }
        if (n >= 2 && n_in < 2) {
          // Several pairs but no two agree. On a steep flank only the mirror camera on the flank's side sees
          // it well; the others look at it edge-on (or at its back) and their matches are the wrong ones. The
          // estimate whose own surface faces its camera clearly best is kept; otherwise there is no
          // majority and no trustworthy depth.
          int best = -1;
          double best_cos = -2, second_cos = -2;
          if (arbitrate)
            for (int i = 0; i < n; ++i) {
              cv::Vec3d normal;
              if (!pairSurfaceNormal(depth[static_cast<size_t>(idx[i])], rays, u, v, 1, &normal)) continue;
              const cv::Vec2d r = rays.at<cv::Vec2d>(v, u);
              const cv::Vec3d X(r[0] * zk[i], r[1] * zk[i], zk[i]);
              const cv::Vec3d to_cam = o.camera_centres[static_cast<size_t>(idx[i])] - X;
              const double cs_i = normal.dot(to_cam) / cv::norm(to_cam);
              if (cs_i > best_cos)
                second_cos = best_cos, best_cos = cs_i, best = i;
              else
                second_cos = std::max(second_cos, cs_i);
            }
          if (best < 0 || best_cos < o.min_visibility_cos || best_cos - second_cos < o.visibility_margin)
            continue;
          for (int i = 0; i < n; ++i) in[i] = i == best;
          n_in = 1;
        }
        if (n_in < min_pairs) continue;
        double sw = 0, sz = 0, ss = 0;
        for (int i = 0; i < n; ++i)
          if (in[i]) {
            const double w = 1.0 / (tk[i] * tk[i]);
            sw += w, sz += w * zk[i], ss += std::max(0.0, sk[i]);
            ++u_used[static_cast<size_t>(idx[i])];
          }
        const double z = sz / sw;
        double var = 0;
        for (int i = 0; i < n; ++i)
          if (in[i]) var += (zk[i] - z) * (zk[i] - z);
        const cv::Vec2d ray = rays.at<cv::Vec2d>(v, u);
        c.xyz.at<cv::Vec3f>(v, u) =
            cv::Vec3f(static_cast<float>(ray[0] * z), static_cast<float>(ray[1] * z), static_cast<float>(z));
        c.spread_mm.at<float>(v, u) = static_cast<float>(std::sqrt(var / n_in));
        c.confidence.at<float>(v, u) = static_cast<float>(std::min(1.0, ss / n_in) * (n_in >= 2 ? 1.0 : 0.5));
        c.pairs.at<uint8_t>(v, u) = static_cast<uint8_t>(n_in);
        if (single_pair && n_in == 1)
          for (int i = 0; i < n; ++i)
            if (in[i]) single_pair->at<uint8_t>(v, u) = static_cast<uint8_t>(idx[i] + 1);
      }
    for (int k = 0; k < P; ++k)
      used[static_cast<size_t>(k)] += u_used[static_cast<size_t>(k)],
          offered[static_cast<size_t>(k)] += u_offered[static_cast<size_t>(k)];
  });
  if (used_out) {
    used_out->clear();
    for (auto& a : used) used_out->push_back(a.load());
  }
  if (offered_out) {
    offered_out->clear();
    for (auto& a : offered) offered_out->push_back(a.load());
  }
}

}  // namespace mvhsi::recon
