// SPDX-License-Identifier: Apache-2.0
// The spatially varying blur every render goes through (defocus, diffraction, lens and sub-surface blur).
#include "sim/render_common.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mvhsi::sim {
namespace {

// Second moment of a blurred impulse along x, in px².
double varianceAlongX(const cv::Mat& img, int x0, int y0, int half) {
  double s = 0, s2 = 0;
  for (int x = x0 - half; x <= x0 + half; ++x) {
    const double v = img.at<float>(y0, x);
    s += v, s2 += v * (x - x0) * (x - x0);
  }
  return s2 / s;
}

// Impulses where the blur must be none (σ 0) and where it must be a Gaussian of σ 2 px, in one image whose
// σ map spans both (so the blur has an unblurred level and several Gaussian levels, as a defocused render has).
TEST(VariableBlurTest, EachPixelGetsItsOwnSigmaAndTheInputIsLeftAlone) {
  cv::Mat img(96, 160, CV_32FC1, cv::Scalar(0));
  img.at<float>(48, 40) = 1;   // σ 0 region
  img.at<float>(48, 120) = 1;  // σ 2 region
  cv::Mat sigma(img.size(), CV_32FC1, cv::Scalar(0));
  sigma.colRange(80, 160).setTo(2.0);
  const cv::Mat before = img.clone();

  const VariableBlur blur(img, sigma);
  const cv::Mat all = blur.all();
  EXPECT_EQ(cv::norm(img, before, cv::NORM_INF), 0) << "the blur wrote into its input";
  EXPECT_NEAR(all.at<float>(48, 40), 1.0, 1e-6);  // a delta stays a delta
  EXPECT_NEAR(varianceAlongX(all, 120, 48, 12), 4.0, 0.1);
  EXPECT_NEAR(cv::sum(all.colRange(100, 140))[0], 1.0, 1e-3);  // energy kept

  // Strips (as the renderers produce them, in parallel) give the same rows as the whole image.
  for (int y0 = 0; y0 < img.rows; y0 += 16) {
    cv::Mat rows;
    blur.rows(y0, std::min(img.rows, y0 + 16), &rows);
    EXPECT_EQ(cv::norm(rows, all.rowRange(y0, std::min(img.rows, y0 + 16)), cv::NORM_INF), 0) << "strip " << y0;
  }
  EXPECT_EQ(cv::norm(img, before, cv::NORM_INF), 0);
}

}  // namespace
}  // namespace mvhsi::sim
