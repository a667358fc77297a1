// SPDX-License-Identifier: Apache-2.0
#include "core/stereo/ncc_matcher.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/stereo/matcher_validation.h"
#include "core/stereo/ncc_kernel.h"

namespace mvhsi::stereo {
namespace {

using detail::NccIsa;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int kDispAlign = 16;  // widest vector (AVX-512 floats)

// Float noise of the running sums is ~1e-6 of n·(μ² + σ²) (images are normalised to unit global variance);
// a window whose variance is below 1e-5·(1 + μ²) has an NCC dominated by that rounding, so it counts as
// textureless (this is ~0.3 % of the image's global standard deviation — far below any usable texture).
constexpr double kMinRelVariance = 1e-5;

// ZNCC is invariant to an affine change of either image, so each is mapped to zero mean and unit variance
// first: float running sums then behave the same for 8-bit, 16-bit and float inputs.
struct Affine {
  double scale = 1.0, offset = 0.0;  // normalised = scale·value + offset
  double sigma = 1.0;                // standard deviation of the original (grey levels)
};

Affine normaliser(const cv::Mat& img) {
  cv::Scalar mean, sd;
  cv::meanStdDev(img, mean, sd);
  Affine a;
  a.sigma = sd[0] > 0 ? sd[0] : 1.0;
  a.scale = 1.0 / a.sigma;
  a.offset = -mean[0] / a.sigma;
  return a;
}

int reflect101(int i, int n) {
  if (n == 1) return 0;
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * n - 2 - i;
  return i;
}

// Running window statistics over one stripe of padded rows: vertical sums per column updated row by row,
// horizontal sums by sliding, all in double (one pass per pixel, so precision is free).
class WindowStats {
 public:
  WindowStats(int cols, int radius) : cols_(cols), r_(radius), sum_(cols), sq_(cols) {}

  void start(const float* const* rows, int y) {
    std::fill(sum_.begin(), sum_.end(), 0.0);
    std::fill(sq_.begin(), sq_.end(), 0.0);
    for (int k = 0; k <= 2 * r_; ++k) add(rows[y + k], 1.0);
  }
  void advance(const float* const* rows, int y) {  // from row y − 1 to row y
    add(rows[y + 2 * r_], 1.0);
    add(rows[y - 1], -1.0);
  }
  // Calls f(c, sum, sum_sq) for every centre c ∈ [r, cols − r).
  template <typename F>
  void forEachWindow(F&& f) const {
    double s = 0, q = 0;
    const int win = 2 * r_ + 1;
    for (int x = 0; x < cols_; ++x) {
      s += sum_[x];
      q += sq_[x];
      if (x >= win) s -= sum_[x - win], q -= sq_[x - win];
      if (x >= win - 1) f(x - r_, s, q);
    }
  }

 private:
  void add(const float* row, double sign) {
    for (int x = 0; x < cols_; ++x) {
      const double v = row[x];
      sum_[x] += sign * v;
      sq_[x] += sign * v * v;
    }
  }
  int cols_, r_;
  std::vector<double> sum_, sq_;
};

NccIsa chooseIsa(NccKernel k) {
  switch (k) {
    case NccKernel::kGeneric: return NccIsa::kGeneric;
    case NccKernel::kAvx2: return NccIsa::kAvx2;
    case NccKernel::kAvx512: return NccIsa::kAvx512;
    case NccKernel::kAuto: break;
  }
  return detail::bestNccIsa();
}

float subpixelOffset(SubpixelFit fit, float cm, float c0, float cp) {
  switch (fit) {
    case SubpixelFit::kEquiangular: {
      const float slope = c0 - std::min(cm, cp);
      return slope > 0 ? (cp - cm) / (2.0f * slope) : 0.0f;
    }
    case SubpixelFit::kGaussian:
      if (cm > 0 && c0 > 0 && cp > 0) {
        const float lm = std::log(cm), l0 = std::log(c0), lp = std::log(cp);
        const float den = lm + lp - 2.0f * l0;
        if (den < 0) return std::clamp((lm - lp) / (2.0f * den), -0.5f, 0.5f);
      }
      [[fallthrough]];
    case SubpixelFit::kParabola: {
      const float den = cm + cp - 2.0f * c0;
      return den < 0 ? std::clamp((cm - cp) / (2.0f * den), -0.5f, 0.5f) : 0.0f;
    }
  }
  return 0.0f;
}

}  // namespace

bool nccKernelSupported(NccKernel kernel) {
  switch (kernel) {
    case NccKernel::kAuto: return true;
    case NccKernel::kGeneric: return detail::nccIsaSupported(NccIsa::kGeneric);
    case NccKernel::kAvx2: return detail::nccIsaSupported(NccIsa::kAvx2);
    case NccKernel::kAvx512: return detail::nccIsaSupported(NccIsa::kAvx512);
  }
  return false;
}

StatusOr<DisparityMap> NccMatcher::match(const cv::Mat& left, const cv::Mat& right, const MatchParams& p) {
  MVHSI_RETURN_IF_ERROR(validateMatchInputs("ncc", left, right, p));
  const NccIsa isa = chooseIsa(options_.kernel);
  if (!detail::nccIsaSupported(isa)) {
    return absl::FailedPreconditionError(
        fmt::format("stereo (ncc): the {} kernel was requested but this CPU does not support it",
                    detail::nccIsaName(isa)));
  }
  try {
    const int W = left.cols, H = left.rows;
    const int win = p.window, r = win / 2;
    const double n = static_cast<double>(win) * win;
    const int D = p.num_disparities, dmin = p.min_disparity;
    const int Dp = (D + kDispAlign - 1) / kDispAlign * kDispAlign;
    const int Wq = W + Dp;

    const Affine la = normaliser(left), ra = normaliser(right);
    cv::Mat l_norm(H, W, CV_32F), r_q(H, Wq, CV_32F, cv::Scalar(0));
    left.convertTo(l_norm, CV_32F, la.scale, la.offset);
    {
      // Right image flipped, so that for a left pixel consecutive disparities are consecutive addresses:
      // r_q(y, q) = right(y, W − 1 − dmin − q), zero outside the image.
      cv::Mat r_norm, r_flip;
      right.convertTo(r_norm, CV_32F, ra.scale, ra.offset);
      cv::flip(r_norm, r_flip, 1);  // r_flip(y, f) = right(y, W − 1 − f), and q = f − dmin
      const int q_lo = std::max(0, -dmin), q_hi = std::min(Wq, W - dmin);
      if (q_hi > q_lo) r_flip.colRange(q_lo + dmin, q_hi + dmin).copyTo(r_q.colRange(q_lo, q_hi));
    }
    std::vector<const float*> l_rows(H + 2 * r), q_rows(H + 2 * r);
    for (int k = 0; k < H + 2 * r; ++k) {
      l_rows[k] = l_norm.ptr<float>(reflect101(k - r, H));
      q_rows[k] = r_q.ptr<float>(reflect101(k - r, H));
    }
    std::vector<float> penalty(Dp, 0.0f);
    for (int j = D; j < Dp; ++j) penalty[j] = kNaN;

    detail::NccKernelArgs args;
    args.width = W;
    args.height = H;
    args.radius = r;
    args.min_disp = dmin;
    args.num_disp = D;
    args.padded_disp = Dp;
    args.left_rows = l_rows.data();
    args.right_q_rows = q_rows.data();
    args.penalty = penalty.data();
    args.want_second = p.uniqueness_ratio > 0;
    const detail::NccRowFn kernel = detail::nccRowFn(isa);

    DisparityMap out;
    out.disparity.create(H, W, CV_32F);
    out.valid.create(H, W, CV_8U);
    out.score.create(H, W, CV_32F);
    // Texture test in the normalised units the statistics are computed in.
    const double tex_var_min = p.min_texture > 0 ? (p.min_texture / la.sigma) * (p.min_texture / la.sigma) : -1.0;
    const auto textured = [](double mean, double var) { return var > kMinRelVariance * (1.0 + mean * mean); };

    // Stripes are fixed by the image, not by the thread count, so results do not depend on the machine's
    // parallelism. Each restarts its running sums (bounding float drift) at a cost of (2r+1)/(2·height) of
    // the vertical work; 8+ stripes keep two or more cores balanced.
    const int stripe_h = std::clamp((H + 15) / 16, 4 * win, 192);
    const int n_stripes = (H + stripe_h - 1) / stripe_h;
    cv::parallel_for_(cv::Range(0, n_stripes), [&](const cv::Range& range) {
      std::vector<float> col(static_cast<std::size_t>(W) * Dp), box(Dp), right_v(Wq);
      std::vector<std::int32_t> best_j(W), right_best_j(W);
      std::vector<float> c0(W), cm(W), cp(W), c2(W), a(W), b(W), lvar(W), mu_q(Wq), s_q(Wq);
      const detail::NccScratch scratch{col.data(), box.data(), right_v.data()};
      const detail::NccRowStats stats{a.data(), b.data(), mu_q.data(), s_q.data()};
      const detail::NccRowOutput row_out{best_j.data(), c0.data(), cm.data(), cp.data(), c2.data(),
                                         right_best_j.data()};
      WindowStats lstats(W, r), qstats(Wq, r);
      for (int s = range.start; s < range.end; ++s) {
        const int y0 = s * stripe_h, y1 = std::min(H, (s + 1) * stripe_h);
        for (int y = y0; y < y1; ++y) {
          const bool first = y == y0;
          if (first) {
            lstats.start(l_rows.data(), y);
            qstats.start(q_rows.data(), y);
          } else {
            lstats.advance(l_rows.data(), y);
            qstats.advance(q_rows.data(), y);
          }
          std::fill(b.begin(), b.end(), 0.0f);
          lstats.forEachWindow([&](int c, double sum, double sq) {
            const double mean = sum / n, var = std::max(0.0, sq / n - mean * mean);
            a[c] = static_cast<float>(sum);
            b[c] = textured(mean, var) ? static_cast<float>(1.0 / std::sqrt(n * var)) : 0.0f;
            lvar[c] = static_cast<float>(var);
          });
          std::fill(mu_q.begin(), mu_q.end(), 0.0f);
          std::fill(s_q.begin(), s_q.end(), kNaN);
          qstats.forEachWindow([&](int q, double sum, double sq) {
            const int xr = W - 1 - dmin - q;
            if (xr < r || xr >= W - r) return;  // right window not inside the image
            const double mean = sum / n, var = std::max(0.0, sq / n - mean * mean);
            mu_q[q] = static_cast<float>(mean);
            if (textured(mean, var)) s_q[q] = static_cast<float>(1.0 / std::sqrt(n * var));
          });

          kernel(args, scratch, y, first, stats, row_out);

          float* disp = out.disparity.ptr<float>(y);
          std::uint8_t* valid = out.valid.ptr<std::uint8_t>(y);
          float* score = out.score.ptr<float>(y);
          for (int x = 0; x < W; ++x) {
            disp[x] = kNaN;
            valid[x] = 0;
            const int j = best_j[x];
            score[x] = j >= 0 ? c0[x] : kNaN;
            if (j < 0) continue;
            if (j == 0 || j == D - 1 || std::isnan(cm[x]) || std::isnan(cp[x])) continue;  // unconfirmed peak
            if (c0[x] < p.min_score) continue;
            if (lvar[x] < tex_var_min) continue;
            if (p.uniqueness_ratio > 0 && !(c0[x] > 0 && c2[x] < (1.0 - p.uniqueness_ratio) * c0[x])) continue;
            if (p.cross_check) {
              const int xr = x - (dmin + j);
              if (xr < 0 || xr >= W) continue;
              const int jr = right_best_j[xr];
              if (jr < 0 || std::abs(jr - j) > p.cross_check_tolerance_px) continue;
            }
            const float delta = p.subpixel ? subpixelOffset(options_.fit, cm[x], c0[x], cp[x]) : 0.0f;
            disp[x] = static_cast<float>(dmin + j) + delta;
            valid[x] = 255;
          }
        }
      }
    }, n_stripes);
    return out;
  } catch (const cv::Exception& e) {
    return absl::InternalError(fmt::format("stereo (ncc): OpenCV failed: {}", e.what()));
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError(
        fmt::format("stereo (ncc): out of memory for a {}x{} pair with {} disparities", left.cols, left.rows,
                    p.num_disparities));
  }
}

}  // namespace mvhsi::stereo
