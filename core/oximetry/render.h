// SPDX-License-Identifier: Apache-2.0
// Colour-mapped StO2 pictures for people: blue = low, red = high saturation (as in the paper's Figs. 12–13).
#pragma once

#include <opencv2/core.hpp>

namespace mvhsi::oximetry {

// BGR colour of a StO2 fraction (clamped to [0, 1]) on the classic "jet" map; grey for NaN.
cv::Vec3b sto2Colour(float sto2);

// The map as an 8-bit BGR image with a labelled colour bar (0–100 %) on its right; NaN pixels dark grey.
// `sto2` is CV_32FC1 (fraction).
cv::Mat renderSto2(const cv::Mat& sto2);

}  // namespace mvhsi::oximetry
