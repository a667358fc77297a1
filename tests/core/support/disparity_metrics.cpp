// SPDX-License-Identifier: Apache-2.0
#include "tests/core/support/disparity_metrics.h"

#include <cmath>
#include <cstdint>

namespace mvhsi::stereo {

StatusOr<DisparityErrorStats> compareDisparity(const cv::Mat& estimate, const cv::Mat& truth,
                                               const cv::Mat& mask) {
  if (estimate.type() != CV_32FC1 || truth.type() != CV_32FC1 || estimate.size() != truth.size() ||
      (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != truth.size()))) {
    return absl::InvalidArgumentError(
        "disparity metrics: estimate and truth must be CV_32FC1 of one size, mask CV_8UC1 of that size or "
        "empty");
  }
  DisparityErrorStats s;
  std::size_t bad1 = 0, bad05 = 0, inl = 0;
  double sq = 0, sq_in = 0, sum_in = 0;
  for (int y = 0; y < truth.rows; ++y) {
    const float* e = estimate.ptr<float>(y);
    const float* t = truth.ptr<float>(y);
    const std::uint8_t* m = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < truth.cols; ++x) {
      if ((m && !m[x]) || !std::isfinite(t[x])) continue;
      ++s.evaluated;
      if (!std::isfinite(e[x])) continue;
      ++s.estimated;
      const double err = static_cast<double>(e[x]) - t[x];
      sq += err * err;
      if (std::abs(err) > 1.0) ++bad1;
      if (std::abs(err) > 0.5) ++bad05;
      if (std::abs(err) <= 1.0) ++inl, sq_in += err * err, sum_in += err;
    }
  }
  if (s.evaluated) {
    s.density = static_cast<double>(s.estimated) / s.evaluated;
    s.bad_1px_or_missing = static_cast<double>(bad1 + (s.evaluated - s.estimated)) / s.evaluated;
  }
  if (s.estimated) {
    s.bad_1px = static_cast<double>(bad1) / s.estimated;
    s.bad_05px = static_cast<double>(bad05) / s.estimated;
    s.rms_px = std::sqrt(sq / s.estimated);
  }
  if (inl) {
    s.rms_inlier_px = std::sqrt(sq_in / inl);
    s.mean_error_px = sum_in / inl;
  }
  return s;
}

double leftRightConsistency(const cv::Mat& left_disp, const cv::Mat& right_disp, double tolerance_px) {
  std::size_t valid = 0, agree = 0;
  for (int y = 0; y < left_disp.rows; ++y) {
    const float* l = left_disp.ptr<float>(y);
    const float* r = right_disp.ptr<float>(y);
    for (int x = 0; x < left_disp.cols; ++x) {
      if (!std::isfinite(l[x])) continue;
      ++valid;
      const int xr = static_cast<int>(std::lround(x - l[x]));
      if (xr >= 0 && xr < right_disp.cols && std::isfinite(r[xr]) && std::abs(r[xr] - l[x]) <= tolerance_px)
        ++agree;
    }
  }
  return valid ? static_cast<double>(agree) / valid : 0.0;
}

}  // namespace mvhsi::stereo
