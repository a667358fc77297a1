// SPDX-License-Identifier: Apache-2.0
#include "core/recon/match_precision.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace mvhsi::recon {
namespace {

// The centroid offset (share of the window's side) from which a window's texture counts as a lone feature.
constexpr double kLoneFeatureOffset = 0.2;

}  // namespace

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

cv::Mat disparityOffsetBias(const cv::Mat& left, const stereo::DisparityMap& dm, int window) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat L;
  left.convertTo(L, CV_64F);
  // g_x² and its first moments in the image coordinates; their window sums give the energy's centroid.
  cv::Mat g2 = cv::Mat::zeros(L.size(), CV_64F), g2x(L.size(), CV_64F), g2y(L.size(), CV_64F);
  for (int y = 0; y < L.rows; ++y) {
    const double* l = L.ptr<double>(y);
    double* g = g2.ptr<double>(y);
    for (int x = 1; x + 1 < L.cols; ++x) g[x] = 0.25 * (l[x + 1] - l[x - 1]) * (l[x + 1] - l[x - 1]);
    for (int x = 0; x < L.cols; ++x) g2x.at<double>(y, x) = g[x] * x, g2y.at<double>(y, x) = g[x] * y;
  }
  const cv::Size box(window, window);
  cv::boxFilter(g2, g2, CV_64F, box, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  cv::boxFilter(g2x, g2x, CV_64F, box, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  cv::boxFilter(g2y, g2y, CV_64F, box, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  const cv::Mat& D = dm.disparity;
  const auto at = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < D.cols && y < D.rows ? D.at<float>(y, x) : nan;
  };
  // The disparity's change per pixel along one axis from the neighbours ±2 (±1) px; 0 where neither exists.
  const auto gradient = [&](int x, int y, int dx, int dy) {
    for (int s : {2, 1}) {
      const float a = at(x - s * dx, y - s * dy), b = at(x + s * dx, y + s * dy);
      if (std::isfinite(a) && std::isfinite(b)) return (double(b) - a) / (2 * s);
    }
    return 0.0;
  };
  cv::Mat bias(L.size(), CV_32F, cv::Scalar(nan));
  cv::parallel_for_(cv::Range(0, L.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < L.cols; ++x) {
        if (!std::isfinite(D.at<float>(y, x))) continue;
        const double e = g2.at<double>(y, x);
        if (!(e > 0)) {
          bias.at<float>(y, x) = 0;
          continue;
        }
        const double dx = g2x.at<double>(y, x) / e - x, dy = g2y.at<double>(y, x) / e - y;
        // A window whose texture is spread over it (paper grain, skin) has its centroid near the centre, and
        // the slanted-window refinement follows the surface there; a lone feature off the centre (an edge
        // beside blank paper) is what this bias describes.
        if (std::hypot(dx, dy) < kLoneFeatureOffset * window) {
          bias.at<float>(y, x) = 0;
          continue;
        }
        bias.at<float>(y, x) =
            static_cast<float>(std::abs(gradient(x, y, 1, 0) * dx + gradient(x, y, 0, 1) * dy));
      }
  });
  return bias;
}

}  // namespace mvhsi::recon
