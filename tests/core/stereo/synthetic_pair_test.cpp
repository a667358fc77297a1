// SPDX-License-Identifier: Apache-2.0
// The ground-truth generator must itself be right, or every accuracy test above it means nothing.
#include "tests/core/support/synthetic_pair.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace mvhsi::stereo {
namespace {

SyntheticSensor noiselessFloat(cv::Size size) {
  SyntheticSensor s;
  s.size = size;
  s.depth = CV_32F;
  s.read_noise = 0.0;
  s.electrons_per_level = 0.0;
  return s;
}

TEST(SyntheticPair, IntegerDisparityIsAnExactShift) {
  auto pair = renderSyntheticPair(planeScene(5.0, 0.0, 0.0), noiselessFloat({64, 32}));
  ASSERT_TRUE(pair.ok()) << pair.status();
  for (int y = 0; y < 32; ++y) {
    for (int x = 5; x < 64; ++x) ASSERT_EQ(pair->right.at<float>(y, x - 5), pair->left.at<float>(y, x));
  }
  EXPECT_EQ(cv::countNonZero(pair->occluded(cv::Rect(0, 0, 5, 32))), 5 * 32)
      << "left 5 columns leave the frame";
  EXPECT_EQ(cv::countNonZero(pair->occluded(cv::Rect(5, 0, 59, 32))), 0);
}

TEST(SyntheticPair, SubPixelShiftIsBandLimitedInterpolation) {
  // A half-pixel shift through a low-pass interpolator (linear: variance × ≈ 0.75 for this band) would
  // change the texture's contrast and bias every matcher; windowed sinc keeps it within ~0.5 %.
  auto whole = renderSyntheticPair(planeScene(5.0, 0.0, 0.0), noiselessFloat({256, 64}));
  auto half = renderSyntheticPair(planeScene(5.5, 0.0, 0.0), noiselessFloat({256, 64}));
  ASSERT_TRUE(whole.ok() && half.ok());
  cv::Scalar m0, s0, m1, s1;
  cv::meanStdDev(whole->right(cv::Rect(20, 0, 216, 64)), m0, s0);
  cv::meanStdDev(half->right(cv::Rect(20, 0, 216, 64)), m1, s1);
  EXPECT_NEAR(s1[0] / s0[0], 1.0, 0.01);
  // And it lies between its neighbours: the half-shifted image correlates equally with both.
  // right_half(x) = T(x + 5.5) lies between right_whole(x) = T(x + 5) and right_whole(x + 1) = T(x + 6).
  cv::Mat a = whole->right(cv::Rect(20, 0, 200, 64)), b = whole->right(cv::Rect(21, 0, 200, 64));
  cv::Mat h = half->right(cv::Rect(20, 0, 200, 64));
  cv::Mat ra, rb;
  cv::matchTemplate(h, a, ra, cv::TM_CCOEFF_NORMED);
  cv::matchTemplate(h, b, rb, cv::TM_CCOEFF_NORMED);
  EXPECT_NEAR(ra.at<float>(0, 0), rb.at<float>(0, 0), 0.01);
}

TEST(SyntheticPair, StepSceneOccludesTheBandLeftOfTheBox) {
  auto pair =
      renderSyntheticPair(stepScene(10.0, 30.0, cv::Rect2d(150, 60, 100, 120)), noiselessFloat({320, 240}));
  ASSERT_TRUE(pair.ok());
  EXPECT_EQ(pair->disparity.at<float>(100, 200), 30.0f);
  EXPECT_EQ(pair->disparity.at<float>(100, 100), 10.0f);
  // The band x ∈ [150 − 20, 150) of the box rows is hidden behind the box in the right view.
  EXPECT_EQ(cv::countNonZero(pair->occluded(cv::Rect(130, 60, 20, 120))), 20 * 120);
  EXPECT_EQ(cv::countNonZero(pair->occluded(cv::Rect(10, 0, 120, 240))), 0);
  EXPECT_EQ(cv::countNonZero(pair->occluded(cv::Rect(150, 0, 170, 240))), 0);
  // The right view shows the box shifted by 30 px and the background by 10 px.
  EXPECT_EQ(pair->right.at<float>(100, 170), pair->left.at<float>(100, 200));
  EXPECT_EQ(pair->right.at<float>(100, 90), pair->left.at<float>(100, 100));
}

TEST(SyntheticPair, SensorAppliesGainOffsetNoiseAndDepth) {
  SyntheticSensor s;
  s.size = {128, 96};
  std::vector<SyntheticSurface> flat = planeScene(0.0, 0.0, 0.0);
  flat[0].contrast = 0.0;
  s.right_gain = 0.5;
  s.right_offset = 20.0;
  auto pair = renderSyntheticPair(flat, s);
  ASSERT_TRUE(pair.ok());
  ASSERT_EQ(pair->left.type(), CV_8UC1);
  cv::Scalar ml, sl, mr, sr;
  cv::meanStdDev(pair->left, ml, sl);
  cv::meanStdDev(pair->right, mr, sr);
  EXPECT_NEAR(ml[0], 128.0, 0.2);
  EXPECT_NEAR(mr[0], 0.5 * 128.0 + 20.0, 0.2);
  // σ² = read² + level/150 + 1/12 (quantisation): 0.25 + 0.853 + 0.083 → 1.09.
  EXPECT_NEAR(sl[0], std::sqrt(0.25 + 128.0 / 150.0 + 1.0 / 12.0), 0.05);
  s.depth = CV_16U;
  auto p16 = renderSyntheticPair(flat, s);
  ASSERT_TRUE(p16.ok());
  EXPECT_EQ(p16->left.type(), CV_16UC1);
}

TEST(SyntheticPair, RejectsBadScenes) {
  EXPECT_EQ(renderSyntheticPair({}, SyntheticSensor{}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(renderSyntheticPair({SyntheticSurface{}}, SyntheticSensor{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  SyntheticSensor s;
  s.depth = CV_64F;
  EXPECT_EQ(renderSyntheticPair(planeScene(1, 0, 0), s).status().code(), absl::StatusCode::kInvalidArgument);
  s = SyntheticSensor{};
  s.max_frequency = 0.7;
  EXPECT_EQ(renderSyntheticPair(planeScene(1, 0, 0), s).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mvhsi::stereo
