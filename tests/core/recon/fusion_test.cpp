// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>

#include "core/recon/reconstructor.h"

namespace mvhsi::recon {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

struct PairDepths {
  std::vector<cv::Mat> depth, score;
  std::vector<double> inv_fb;
  cv::Mat rays;
};

// Four pairs with f = 3273 px and B = 70 mm: one pixel of disparity is 170²/(3273·70) = 0.126 mm at 170 mm.
PairDepths makeDepths(std::initializer_list<float> z) {
  PairDepths s;
  for (float v : z) {
    s.depth.push_back(cv::Mat(1, 1, CV_32F, cv::Scalar(v)));
    s.score.push_back(cv::Mat(1, 1, CV_32F, cv::Scalar(0.9)));
    s.inv_fb.push_back(1.0 / (3273.0 * 70.0));
  }
  s.rays = cv::Mat(1, 1, CV_64FC2, cv::Scalar(0.1, -0.05));
  return s;
}

TEST(FusionTest, AveragesAgreeingPairsAndRejectsAnOutlier) {
  PairDepths s = makeDepths({170.00f, 170.02f, 169.99f, 171.0f});  // the last pair is off by 8 px of disparity
  PointCloud c;
  std::vector<int> used, offered;
  fuseDepths(s.depth, s.score, s.inv_fb, s.rays, 1.0, 1, &c, &used, &offered);
  ASSERT_EQ(c.pairs.at<uint8_t>(0, 0), 3);
  const float z = c.xyz.at<cv::Vec3f>(0, 0)[2];
  EXPECT_NEAR(z, (170.00 + 170.02 + 169.99) / 3, 1e-4);
  EXPECT_NEAR(c.xyz.at<cv::Vec3f>(0, 0)[0], 0.1 * z, 1e-4);  // on the pixel's ray
  EXPECT_NEAR(c.xyz.at<cv::Vec3f>(0, 0)[1], -0.05 * z, 1e-4);
  EXPECT_NEAR(c.spread_mm.at<float>(0, 0), 0.0125, 0.001);  // population std of the three
  EXPECT_NEAR(c.confidence.at<float>(0, 0), 0.9, 1e-6);
  EXPECT_EQ(used[3], 0);
  EXPECT_EQ(offered[3], 1);
}

TEST(FusionTest, TwoDisagreeingPairsGiveNoPoint) {
  PairDepths s = makeDepths({170.0f, 170.5f, kNaN, kNaN});  // 4 px apart
  PointCloud c;
  fuseDepths(s.depth, s.score, s.inv_fb, s.rays, 1.0, 1, &c);
  EXPECT_EQ(c.pairs.at<uint8_t>(0, 0), 0);
  EXPECT_TRUE(std::isnan(c.xyz.at<cv::Vec3f>(0, 0)[2]));
  PairDepths agree = makeDepths({170.0f, 170.1f, kNaN, kNaN});  // 0.8 px apart: within tolerance
  fuseDepths(agree.depth, agree.score, agree.inv_fb, agree.rays, 1.0, 1, &c);
  EXPECT_EQ(c.pairs.at<uint8_t>(0, 0), 2);
  EXPECT_NEAR(c.xyz.at<cv::Vec3f>(0, 0)[2], 170.05, 1e-4);
}

TEST(FusionTest, SinglePairIsKeptWithHalfConfidenceUnlessTwoAreRequired) {
  PairDepths s = makeDepths({kNaN, 172.0f, kNaN, kNaN});
  PointCloud c;
  fuseDepths(s.depth, s.score, s.inv_fb, s.rays, 1.0, 1, &c);
  EXPECT_EQ(c.pairs.at<uint8_t>(0, 0), 1);
  EXPECT_NEAR(c.confidence.at<float>(0, 0), 0.45, 1e-6);
  EXPECT_EQ(c.spread_mm.at<float>(0, 0), 0.f);
  fuseDepths(s.depth, s.score, s.inv_fb, s.rays, 1.0, 2, &c);
  EXPECT_EQ(c.pairs.at<uint8_t>(0, 0), 0);
}

}  // namespace
}  // namespace mvhsi::recon
