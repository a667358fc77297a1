// SPDX-License-Identifier: Apache-2.0
#include "tests/core/support/disparity_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace mvhsi::stereo {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

TEST(DisparityMetrics, CountsBadPixelsHolesAndRms) {
  const cv::Mat truth = (cv::Mat_<float>(1, 5) << 10, 10, 10, 10, kNaN);
  const cv::Mat est = (cv::Mat_<float>(1, 5) << 10.2f, 9.4f, 13.0f, kNaN, 5.0f);
  auto s = compareDisparity(est, truth);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->evaluated, 4u);  // NaN truth is not evaluated
  EXPECT_EQ(s->estimated, 3u);
  EXPECT_DOUBLE_EQ(s->density, 0.75);
  EXPECT_NEAR(s->bad_1px, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(s->bad_05px, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(s->bad_1px_or_missing, 2.0 / 4.0, 1e-12);
  EXPECT_NEAR(s->rms_px, std::sqrt((0.04 + 0.36 + 9.0) / 3.0), 1e-6);
  EXPECT_NEAR(s->rms_inlier_px, std::sqrt((0.04 + 0.36) / 2.0), 1e-6);
  EXPECT_NEAR(s->mean_error_px, (0.2 - 0.6) / 2.0, 1e-6);
}

TEST(DisparityMetrics, MaskAndTypeChecks) {
  const cv::Mat truth(2, 2, CV_32F, cv::Scalar(1)), est(2, 2, CV_32F, cv::Scalar(3));
  cv::Mat mask(2, 2, CV_8U, cv::Scalar(0));
  mask.at<std::uint8_t>(0, 0) = 255;
  auto s = compareDisparity(est, truth, mask);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->evaluated, 1u);
  EXPECT_FALSE(compareDisparity(cv::Mat(2, 2, CV_8U), truth).ok());
  EXPECT_FALSE(compareDisparity(est, truth, cv::Mat(3, 3, CV_8U)).ok());
}

TEST(DisparityMetrics, LeftRightConsistency) {
  // Left pixel x with d = 2 maps to right x − 2, whose right disparity must also be 2.
  const cv::Mat left = (cv::Mat_<float>(1, 4) << kNaN, kNaN, 2.0f, 2.0f);
  const cv::Mat right = (cv::Mat_<float>(1, 4) << 2.2f, 5.0f, kNaN, kNaN);
  EXPECT_DOUBLE_EQ(leftRightConsistency(left, right, 1.0), 0.5);
}

}  // namespace
}  // namespace mvhsi::stereo
