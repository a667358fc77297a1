// SPDX-License-Identifier: Apache-2.0
#include "core/stereo/surface_refine.h"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace mvhsi::stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// 1-D Gaussian (normalised to sum 1) times t^power, t = −K…K.
cv::Mat kernel(double sigma, int K, int power) {
  cv::Mat k(2 * K + 1, 1, CV_32F);
  double sum = 0;
  for (int t = -K; t <= K; ++t) sum += std::exp(-0.5 * t * t / (sigma * sigma));
  for (int t = -K; t <= K; ++t)
    k.at<float>(t + K) =
        static_cast<float>(std::pow(double(t), power) * std::exp(-0.5 * t * t / (sigma * sigma)) / sum);
  return k;
}

// Bilinear sample of a CV_32F row at fractional x (NaN outside or next to NaN).
inline float sampleRow(const float* row, int W, double x) {
  const int x0 = static_cast<int>(std::floor(x));
  if (x0 < 0 || x0 + 1 >= W) {
    if (x0 == W - 1 && x - x0 == 0.0) return row[x0];
    return kNaN;
  }
  const double f = x - x0;
  return static_cast<float>((1 - f) * row[x0] + f * row[x0 + 1]);
}

// Lanczos-4 weights of the 8 taps x0 − 3 … x0 + 4 around x = x0 + f, at f = i / kSteps, normalised to sum
// 1: cv::remap's (OpenCV's interpolateLanczos4, one sine and cosine give all eight) at its INTER_TAB_SIZE
// steps, so the warp is the one the refinement was measured with, to the bit. (A finer table matched the
// cylinder board a little better, RMS 0.0224 → 0.0217 mm, but filled 0.07 % less of it.)
class Lanczos4Table {
 public:
  static constexpr int kSteps = 32;
  Lanczos4Table() : w_(kSteps) {
    // imgwarp.cpp's interpolateLanczos4 step for step, in its float and double, so the sums match bit for
    // bit.
    constexpr double s45 = 0.70710678118654752440084436210485;
    constexpr double cs[8][2] = {{1, 0},  {-s45, -s45}, {0, 1},  {s45, -s45},
                                 {-1, 0}, {s45, s45},   {0, -1}, {-s45, s45}};
    const float scale = 1.0f / kSteps;
    for (int i = 0; i < kSteps; ++i) {
      const float x = static_cast<float>(i) * scale;
      std::array<float, 8>& w = w_[static_cast<size_t>(i)];
      if (x < FLT_EPSILON) {
        w.fill(0.0f), w[3] = 1.0f;
        continue;
      }
      float sum = 0;
      const double y0 = -(x + 3) * CV_PI * 0.25, s0 = std::sin(y0), c0 = std::cos(y0);
      for (int k = 0; k < 8; ++k) {
        const double y = -(x + 3 - static_cast<float>(k)) * CV_PI * 0.25;
        w[static_cast<size_t>(k)] = static_cast<float>((cs[k][0] * s0 + cs[k][1] * c0) / (y * y));
        sum += w[static_cast<size_t>(k)];
      }
      sum = 1.0f / sum;
      for (float& v : w) v *= sum;
    }
  }
  const std::array<float, 8>& at(int i) const { return w_[static_cast<size_t>(i)]; }

 private:
  std::vector<std::array<float, 8>> w_;
};

}  // namespace

void warpAlongRows(const cv::Mat& right, const cv::Mat& pred, cv::Mat* warped) {
  CV_Assert(right.type() == CV_32F && pred.type() == CV_32F && pred.size() == right.size());
  const Lanczos4Table table;
  const int W = right.cols, H = right.rows;
  warped->create(right.size(), CV_32F);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* p = pred.ptr<float>(y);
      const float* r = right.ptr<float>(y);
      float* out = warped->ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        const float xs = static_cast<float>(x) - p[x];             // in float, as remap's map was
        if (!(xs > -8.0f && xs < static_cast<float>(W) + 8.0f)) {  // also NaN
          out[x] = 0.0f;
          continue;
        }
        // remap's fixed point: the position rounded to 1/kSteps px, split into pixel and step.
        const int fixed = cvRound(xs * Lanczos4Table::kSteps);
        const int x0 = fixed >> 5, i = fixed & (Lanczos4Table::kSteps - 1);
        static_assert(Lanczos4Table::kSteps == 32, "the shift above");
        const std::array<float, 8>& w = table.at(i);
        const int first = x0 - 3;
        float sum = 0.0f;
        if (first >= 0 && first + 8 <= W) {
          for (int k = 0; k < 8; ++k) sum += w[static_cast<size_t>(k)] * r[first + k];
        } else {
          for (int k = std::max(0, -first); k < 8 && first + k < W; ++k)
            sum += w[static_cast<size_t>(k)] * r[first + k];
        }
        out[x] = sum;
      }
    }
  });
}

void antialiasMinifiedWarp(const cv::Mat& right, const cv::Mat& pred, cv::Mat* warped) {
  CV_Assert(right.type() == CV_32F && pred.type() == CV_32F && warped->type() == CV_32F);
  const int W = right.cols, H = right.rows;
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* p = pred.ptr<float>(y);
      const float* r = right.ptr<float>(y);
      float* out = warped->ptr<float>(y);
      for (int x = 1; x + 1 < W; ++x) {
        if (!std::isfinite(p[x - 1]) || !std::isfinite(p[x + 1]) || !std::isfinite(p[x])) continue;
        // Right pixels per left pixel along the row: |d(x − p(x))/dx|.
        const double stretch = std::abs(1.0 - 0.5 * (p[x + 1] - p[x - 1]));
        if (stretch <= 1.25) continue;
        // The left pixel integrated a footprint `stretch` right pixels wide; each right pixel already
        // integrated one: the missing box variance is (stretch² − 1)/12 px².
        const double sigma = std::sqrt((stretch * stretch - 1.0) / 12.0);
        const double xs = x - p[x];
        const int K = static_cast<int>(std::ceil(3 * sigma / 0.5));
        double sum = 0, wsum = 0;
        for (int t = -K; t <= K; ++t) {
          const double dx = 0.5 * t;
          const float v = sampleRow(r, W, xs + dx);
          if (!std::isfinite(v)) continue;
          const double w = std::exp(-0.5 * dx * dx / (sigma * sigma));
          sum += w * v, wsum += w;
        }
        if (wsum > 0) out[x] = static_cast<float>(sum / wsum);
      }
    }
  });
}

cv::Mat predictDisparitySurface(const cv::Mat& disparity, const SurfaceRefineOptions& o) {
  CV_Assert(disparity.type() == CV_32F);
  const int s = std::max(1, o.grid_step);
  const int W = disparity.cols, H = disparity.rows;
  const int gw = (W + s - 1) / s, gh = (H + s - 1) / s;
  // Per grid cell: fraction of valid pixels w and their mean disparity times w (block sums / s²).
  cv::Mat w(gh, gw, CV_32F, cv::Scalar(0)), wd(gh, gw, CV_32F, cv::Scalar(0));
  for (int y = 0; y < H; ++y) {
    const float* d = disparity.ptr<float>(y);
    float* wr = w.ptr<float>(y / s);
    float* wdr = wd.ptr<float>(y / s);
    for (int x = 0; x < W; ++x)
      if (std::isfinite(d[x])) wr[x / s] += 1.0f, wdr[x / s] += d[x];
  }
  const float inv = 1.0f / static_cast<float>(s * s);
  w *= inv;
  wd *= inv;
  // First-order normalised convolution: moments of the applicability over the valid samples.
  const double sg = std::max(0.5, o.sigma_px / s);
  const int K = static_cast<int>(std::ceil(3 * sg));
  const cv::Mat k0 = kernel(sg, K, 0), k1 = kernel(sg, K, 1), k2 = kernel(sg, K, 2);
  auto filt = [&](const cv::Mat& src, const cv::Mat& kx, const cv::Mat& ky) {
    cv::Mat dst;
    cv::sepFilter2D(src, dst, CV_32F, kx, ky, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
    return dst;
  };
  const cv::Mat S00 = filt(w, k0, k0), S10 = filt(w, k1, k0), S01 = filt(w, k0, k1), S20 = filt(w, k2, k0),
                S02 = filt(w, k0, k2), S11 = filt(w, k1, k1), T0 = filt(wd, k0, k0), T1 = filt(wd, k1, k0),
                T2 = filt(wd, k0, k1);
  cv::Mat a(gh, gw, CV_32F);
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i) {
      const double s00 = S00.at<float>(j, i);
      if (!(s00 >= o.min_support)) {
        a.at<float>(j, i) = kNaN;
        continue;
      }
      // Normalised (weighted mean) moments; small ridge on the gradient terms keeps one-sided or
      // collinear support solvable.
      const double m10 = S10.at<float>(j, i) / s00, m01 = S01.at<float>(j, i) / s00;
      const double ridge = 1e-6 * sg * sg;
      const double c20 = S20.at<float>(j, i) / s00 - m10 * m10 + ridge,
                   c02 = S02.at<float>(j, i) / s00 - m01 * m01 + ridge,
                   c11 = S11.at<float>(j, i) / s00 - m10 * m01;
      const double mean = T0.at<float>(j, i) / s00;
      const double v1 = T1.at<float>(j, i) / s00 - m10 * mean, v2 = T2.at<float>(j, i) / s00 - m01 * mean;
      const double det = c20 * c02 - c11 * c11;
      double gx = 0, gy = 0;
      if (det > 1e-9 * sg * sg * sg * sg) {
        gx = (c02 * v1 - c11 * v2) / det;
        gy = (c20 * v2 - c11 * v1) / det;
      }
      // Plane through the weighted centroid (m10, m01) with gradient (gx, gy), evaluated at the cell (0, 0).
      a.at<float>(j, i) = static_cast<float>(mean - gx * m10 - gy * m01);
      // Gradients are per grid cell; the cell centre is at s·i + (s − 1)/2 in pixels (resize below agrees).
    }
  cv::Mat full;
  cv::resize(a, full, cv::Size(gw * s, gh * s), 0, 0, cv::INTER_LINEAR);
  return full(cv::Rect(0, 0, W, H)).clone();
}

StatusOr<DisparityMap> refineOnPredictedSurface(StereoMatcher& matcher, const cv::Mat& left_in,
                                                const cv::Mat& right_in, const MatchParams& params,
                                                const DisparityMap& initial, const SurfaceRefineOptions& o,
                                                SurfaceRefineStats* stats) {
  if (initial.disparity.type() != CV_32F || initial.disparity.size() != left_in.size())
    return absl::InvalidArgumentError(
        "surface refinement: the initial disparity must be CV_32F on the left grid");
  if (o.search_px < 2)
    return absl::InvalidArgumentError(
        fmt::format("surface refinement: search_px must be ≥ 2, got {}", o.search_px));
  DisparityMap cur;
  cur.disparity = initial.disparity.clone();
  cur.score =
      initial.score.empty() ? cv::Mat(left_in.size(), CV_32F, cv::Scalar(kNaN)) : initial.score.clone();
  SurfaceRefineStats st;
  if (o.passes <= 0) {
    cur.valid = initial.valid.empty() ? cv::Mat(left_in.size(), CV_8U, cv::Scalar(0)) : initial.valid.clone();
    for (int y = 0; y < cur.disparity.rows; ++y)
      for (int x = 0; x < cur.disparity.cols; ++x)
        cur.valid.at<uint8_t>(y, x) = std::isfinite(cur.disparity.at<float>(y, x)) ? 255 : 0;
    if (stats) *stats = st;
    return cur;
  }
  // Resample in float: an 8-bit warped image would add a second quantisation.
  cv::Mat left, right;
  left_in.convertTo(left, CV_32F);
  right_in.convertTo(right, CV_32F);
  const int W = left.cols, H = left.rows;
  MatchParams mp = params;
  mp.min_disparity = -o.search_px;
  mp.num_disparities = 2 * o.search_px;
  mp.min_score = std::max(params.min_score, o.min_score);
  for (int pass = 0; pass < o.passes; ++pass) {
    const cv::Mat pred = predictDisparitySurface(cur.disparity, o);
    cv::Mat warped;
    warpAlongRows(right, pred, &warped);
    if (o.antialias) antialiasMinifiedWarp(right, pred, &warped);
    MVHSI_ASSIGN_OR_RETURN(DisparityMap r, matcher.match(left, warped, mp));
    ++st.passes;
    int added = 0, replaced = 0;
    for (int y = 0; y < H; ++y) {
      const float* p = pred.ptr<float>(y);
      const float* d2 = r.disparity.ptr<float>(y);
      const float* s2 = r.score.empty() ? nullptr : r.score.ptr<float>(y);
      float* d = cur.disparity.ptr<float>(y);
      float* sc = cur.score.ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        if (!std::isfinite(d2[x]) || !std::isfinite(p[x])) continue;
        // Right pixel = x − d₂ in the warped image = (x − d₂) − p(x − d₂) in the right image.
        const float pr = sampleRow(p, W, x - d2[x]);
        if (!std::isfinite(pr)) continue;
        const float total = d2[x] + pr;
        if (!std::isfinite(d[x])) {
          d[x] = total, ++added;
        } else if (o.replace_by_score && s2 && s2[x] > sc[x]) {
          d[x] = total, ++replaced;
        } else {
          continue;
        }
        if (s2) sc[x] = s2[x];
      }
    }
    st.added += added;
    st.replaced += replaced;
  }
  cur.valid.create(left.size(), CV_8U);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      cur.valid.at<uint8_t>(y, x) = std::isfinite(cur.disparity.at<float>(y, x)) ? 255 : 0;
  if (stats) *stats = st;
  return cur;
}

}  // namespace mvhsi::stereo
