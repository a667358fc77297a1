// SPDX-License-Identifier: Apache-2.0
// Accuracy of a disparity map against ground truth, in the terms stereo benchmarks use.
#pragma once

#include <cstddef>
#include <opencv2/core.hpp>

#include "core/base/status.h"

namespace mvhsi::stereo {

struct DisparityErrorStats {
  std::size_t evaluated = 0;      // pixels with finite truth inside the mask
  std::size_t estimated = 0;      // of those, with a finite estimate
  double density = 0;             // estimated / evaluated
  double bad_1px = 0;             // fraction of estimates with |error| > 1 px
  double bad_05px = 0;            // … > 0.5 px
  double bad_1px_or_missing = 0;  // (estimates with |error| > 1 px + missing) / evaluated
  double rms_px = 0;              // RMS error of all estimates
  double rms_inlier_px = 0;       // RMS error of estimates with |error| ≤ 1 px (the sub-pixel accuracy)
  double mean_error_px = 0;       // mean signed error of inliers (bias)
};

// `estimate` and `truth` CV_32F of one size (NaN = none); `mask` CV_8U (255 = evaluate) or empty (all).
StatusOr<DisparityErrorStats> compareDisparity(const cv::Mat& estimate, const cv::Mat& truth,
                                               const cv::Mat& mask = {});

// Fraction of valid left disparities d(x) whose right-image disparity at x − d agrees within tolerance_px —
// a ground-truth-free consistency measure for real pairs. Both maps CV_32F, NaN = none.
double leftRightConsistency(const cv::Mat& left_disp, const cv::Mat& right_disp, double tolerance_px = 1.0);

}  // namespace mvhsi::stereo
