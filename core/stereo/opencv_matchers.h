// SPDX-License-Identifier: Apache-2.0
// OpenCV baselines behind the StereoMatcher interface, so bench/stereo compares them with "ncc" on the same
// pairs. Both run on 8-bit images: CV_16U/CV_32F pairs are mapped to 0…255 with one affine map shared by
// the two images (0.1 %–99.9 % of their joint grey levels), which keeps the pair photometrically consistent.
#pragma once

#include <string>

#include "core/stereo/stereo_matcher.h"

namespace mvhsi::stereo {

// "opencv-bm": cv::StereoBM (x-Sobel prefilter, SAD, its own V-shaped sub-pixel fit).
// Parameter mapping: num_disparities is rounded up to a multiple of 16 (results outside the requested range
// become invalid); window → blockSize (OpenCV needs 5…255 and < image size: InvalidArgument otherwise);
// cross_check → disp12MaxDiff = round(tolerance); uniqueness_ratio → uniquenessRatio = round(100·ratio);
// min_texture → the same window standard-deviation test as "ncc" (StereoBM's own textureThreshold is off);
// subpixel = false rounds to integers; min_score does not apply. score is NaN (no comparable quality).
class OpenCvBmMatcher final : public StereoMatcher {
 public:
  std::string name() const override { return "opencv-bm"; }
  StatusOr<DisparityMap> match(const cv::Mat& left, const cv::Mat& right, const MatchParams& params) override;
};

// "opencv-sgbm": cv::StereoSGBM (MODE_SGBM, 5 paths), P1 = 8·w², P2 = 32·w² (OpenCV's suggested values for a
// blockSize w = window, which must be odd ≥ 1… here ≥ 3 like every matcher), preFilterCap 63, no speckle
// filter. Same range/cross-check/uniqueness/texture/subpixel mapping as "opencv-bm"; score is NaN.
class OpenCvSgbmMatcher final : public StereoMatcher {
 public:
  std::string name() const override { return "opencv-sgbm"; }
  StatusOr<DisparityMap> match(const cv::Mat& left, const cv::Mat& right, const MatchParams& params) override;
};

}  // namespace mvhsi::stereo
