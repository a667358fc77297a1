// SPDX-License-Identifier: Apache-2.0
// Counts of a mask's set pixels over rectangles, each in O(1) from the mask's integral image: the evidence
// rules (hole filling, the single-pair and off-surface rules) ask how much support lies around a pixel.
#pragma once

#include <algorithm>
#include <opencv2/imgproc.hpp>

namespace mvhsi::recon {

class MaskCounts {
 public:
  // `mask`: CV_8U, 0 or 255.
  explicit MaskCounts(const cv::Mat& mask) : width_(mask.cols), height_(mask.rows) {
    cv::integral(mask / 255, ii_, CV_32S);
  }

  // Set pixels in [x0, x1] × [y0, y1], clipped to the image.
  int count(int x0, int y0, int x1, int y1) const {
    x0 = std::max(x0, 0), y0 = std::max(y0, 0), x1 = std::min(x1, width_ - 1), y1 = std::min(y1, height_ - 1);
    if (x0 > x1 || y0 > y1) return 0;
    return ii_.at<int>(y1 + 1, x1 + 1) - ii_.at<int>(y0, x1 + 1) - ii_.at<int>(y1 + 1, x0) +
           ii_.at<int>(y0, x0);
  }

  // Set pixels in each quadrant within R of (u, v): a few (max(4, R²/100)), not a line of noise. A surface
  // fitted there interpolates.
  bool surrounded(int u, int v, int R) const {
    const int need = std::max(4, R * R / 100);
    return count(u - R, v - R, u, v) >= need && count(u, v - R, u + R, v) >= need &&
           count(u - R, v, u, v + R) >= need && count(u, v, u + R, v + R) >= need;
  }

 private:
  cv::Mat ii_;
  int width_, height_;
};

}  // namespace mvhsi::recon
