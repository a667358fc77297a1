// SPDX-License-Identifier: Apache-2.0
// The depth-dependent optics blur of both renderers (defocus, diffraction, lens).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace mvhsi::sim {

// Spatially varying Gaussian blur: out(x) ≈ (G_σ(x) * img)(x), by blending a few Gaussian levels
// (ratio 1.4) linearly in σ; a narrow σ range (max/min < 1.15) uses one level at the mean σ (a ≤ 7 %
// error in the blur width). img CV_32FC1 or CV_32FC3, sigma CV_32FC1 (px). Rows can be produced strip
// by strip (for fusing with the sensor stage).
class VariableBlur {
 public:
  VariableBlur(const cv::Mat& img, const cv::Mat& sigma);
  void rows(int y0, int y1, cv::Mat* out) const;  // blurred rows [y0, y1)
  cv::Mat all() const;

 private:
  const cv::Mat& img_;
  const cv::Mat& sigma_;
  std::vector<double> levels_;
  bool identity_ = false;
};
inline cv::Mat variableBlur(const cv::Mat& img, const cv::Mat& sigma) {
  return VariableBlur(img, sigma).all();
}

}  // namespace mvhsi::sim
