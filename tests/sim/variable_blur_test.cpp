// SPDX-License-Identifier: Apache-2.0
// The spatially varying blur every render goes through (defocus, diffraction, lens and sub-surface blur).
#include "sim/variable_blur.h"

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
// σ map spans both (so the blur has an unblurred level and several Gaussian levels, as a defocused render
// has).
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
    EXPECT_EQ(cv::norm(rows, all.rowRange(y0, std::min(img.rows, y0 + 16)), cv::NORM_INF), 0)
        << "strip " << y0;
  }
  EXPECT_EQ(cv::norm(img, before, cv::NORM_INF), 0);
}

// Each tile blends only the levels its own σ range needs: if one it needs were left out, its pixels' level
// weights would not sum to one and a uniform image would come out darker there. The σ map has ramps across
// tile borders (x = 256, 512), jumps and an unblurred region.
TEST(VariableBlurTest, AUniformImageStaysUniformWhateverTheSigmaMap) {
  cv::Mat img(90, 700, CV_32FC3, cv::Scalar(0.25, 0.5, 1.0));
  cv::Mat sigma(img.size(), CV_32FC1);
  for (int y = 0; y < sigma.rows; ++y)
    for (int x = 0; x < sigma.cols; ++x)
      sigma.at<float>(y, x) = x < 100                 ? 0.1f
                              : x < 400               ? float(0.3 + 3.0 * (x - 100) / 300.0)
                              : (y / 10 + x / 37) % 2 ? 0.7f
                                                      : 2.9f;
  const cv::Mat out = VariableBlur(img, sigma).all();
  EXPECT_LT(cv::norm(out, img, cv::NORM_INF), 1e-5);
}

// The impulse width follows σ across tile borders (level blending within ~7 % of the width, i.e. ~15 % in
// variance).
TEST(VariableBlurTest, ImpulseWidthFollowsSigmaAcrossTileBorders) {
  cv::Mat img(64, 900, CV_32FC1, cv::Scalar(0));
  cv::Mat sigma(img.size(), CV_32FC1);
  for (int x = 0; x < sigma.cols; ++x) sigma.col(x).setTo(0.6 + 2.4 * x / 899.0);
  const int xs[] = {60, 255, 256, 257, 470, 512, 700, 840};
  for (int x : xs) img.at<float>(32, x) = 1;
  const cv::Mat out = VariableBlur(img, sigma).all();
  for (int x : xs) {
    // Impulses are ≥ 40 px apart except the adjacent ones at the tile borders; measure those together.
    if (x == 255 || x == 256 || x == 257) continue;
    const double s = sigma.at<float>(32, x);
    EXPECT_NEAR(varianceAlongX(out, x, 32, 10), s * s, 0.15 * s * s) << "x " << x;
  }
  // The three impulses at 255–257: their joint variance about 256 is σ² + 2/3 px².
  const double s = sigma.at<float>(32, 256);
  EXPECT_NEAR(varianceAlongX(out, 256, 32, 12), s * s + 2.0 / 3.0, 0.15 * s * s);
}

}  // namespace
}  // namespace mvhsi::sim
