// SPDX-License-Identifier: Apache-2.0
#include "core/recon/match_precision.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace mvhsi::recon {

cv::Mat disparitySigma(const cv::Mat& left, const stereo::DisparityMap& dm, int window) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  // Window means of L, L² and of the squared central-difference gradient along the rows (double: the
  // variance is a small difference of large sums).
  cv::Mat L;
  left.convertTo(L, CV_64F);
  cv::Mat gx = cv::Mat::zeros(L.size(), CV_64F);
  for (int y = 0; y < L.rows; ++y) {
    const double* l = L.ptr<double>(y);
    double* g = gx.ptr<double>(y);
    for (int x = 1; x + 1 < L.cols; ++x) g[x] = 0.5 * (l[x + 1] - l[x - 1]);
  }
  cv::Mat mean, mean_sq, gx2;
  const cv::Size box(window, window);
  cv::boxFilter(L, mean, CV_64F, box, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::boxFilter(L.mul(L), mean_sq, CV_64F, box, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::boxFilter(gx.mul(gx), gx2, CV_64F, box, cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  const double n = static_cast<double>(window) * window;
  cv::Mat sigma(L.size(), CV_32F, cv::Scalar(nan));
  cv::parallel_for_(cv::Range(0, L.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < L.cols; ++x) {
        const float d = dm.disparity.at<float>(y, x);
        const float rho = dm.score.empty() ? nan : dm.score.at<float>(y, x);
        if (!std::isfinite(d) || !std::isfinite(rho)) continue;
        const double m = mean.at<double>(y, x);
        const double var = std::max(0.0, mean_sq.at<double>(y, x) - m * m);
        const double noise = var * std::clamp(1.0 - double(rho), 0.0, 1.0);  // σ_n²
        const double signal_gx2 = gx2.at<double>(y, x) - 0.5 * noise;        // per pixel
        sigma.at<float>(y, x) =
            signal_gx2 > 0 ? static_cast<float>(std::sqrt(2.0 * noise / (n * signal_gx2))) : inf;
      }
  });
  return sigma;
}

}  // namespace mvhsi::recon
