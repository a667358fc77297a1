// SPDX-License-Identifier: Apache-2.0
// The tissue mask's reasons on fitted spectra (tissue, a white background, a highlight, a shadow, saturation)
// and the regularised map's noise, edge width and mask handling against the Gaussian's theory.
#include "core/oximetry/tissue_map.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/spectral/reflectance.h"
#include "tests/core/oximetry/forward_model.h"

namespace mvhsi::oximetry {
namespace {

const std::vector<double> kBands = {520, 540, 560, 576, 600};

uint8_t code(MaskReason r) { return static_cast<uint8_t>(r); }

// Columns of 8 px, each one kind of pixel: 0 tissue, 1 white background (R 0.8, flat), 2 skin-like tissue
// (c·L 1e-5 M·cm, offset 0.1 OD) under a flat highlight twice its brightest band (above the mask's detection
// limit, (0.7 − min/max)/0.3 × that band), 3 tissue in shadow (×0.02), 4 tissue flagged saturated by the
// calibration.
TEST(TissueMask, ReasonsOnFittedSpectra) {
  const auto table = spectral::ExtinctionTable::prahl();
  const testing::ForwardModel fm(kBands, std::vector<double>(5, 7.0), table);
  std::mt19937_64 rng(3);
  std::vector<cv::Mat> planes(5, cv::Mat(16, 40, CV_32F));
  for (auto& p : planes) p = cv::Mat(16, 40, CV_32F);
  cv::Mat quality(16, 40, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 40; ++x) {
      const int kind = x / 8;
      testing::TissueSample sample = testing::drawSample(rng, 0.7);
      if (kind == 2) sample = {.sto2 = 0.7, .cl = 1e-5, .a = 0.1};
      const auto R = fm.reflectance(sample);
      const double highlight = 2.0 * *std::max_element(R.begin(), R.end());
      for (int k = 0; k < 5; ++k) {
        double r = R[k];
        if (kind == 1) r = 0.8;
        if (kind == 2) r += highlight;
        if (kind == 3) r *= 0.02;
        planes[k].at<float>(y, x) = static_cast<float>(r);
      }
      if (kind == 4) quality.at<uint8_t>(y, x) = spectral::kQualitySaturated;
    }
  }
  std::vector<spectral::Band> bands;
  for (double w : kBands) bands.push_back({w, 7.0, 0.0, 1.0});
  auto cube = spectral::SpectralCube::create(planes, bands, {}, spectral::CubeQuantity::Reflectance).value();
  auto model = OximetryModel::forCube(cube, table);
  ASSERT_TRUE(model.ok()) << model.status();
  auto maps = computeOximetry(cube, quality, *model);
  ASSERT_TRUE(maps.ok()) << maps.status();
  TissueMaskOptions per_pixel;
  per_pixel.window_px = 1;  // the columns are 8 px wide: test the rules, not the window
  const cv::Mat mask = tissueMask(*maps, cube, model->cubeBandIndices(), per_pixel);
  ASSERT_EQ(mask.type(), CV_8UC1);
  const MaskReason expected[5] = {MaskReason::kTissue, MaskReason::kNoHaemoglobin, MaskReason::kSpecular,
                                  MaskReason::kDark, MaskReason::kSaturated};
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 40; ++x) {
      ASSERT_EQ(mask.at<uint8_t>(y, x), code(expected[x / 8]))
          << "column kind " << x / 8 << " at " << x << "," << y << ": got "
          << maskReasonName(static_cast<MaskReason>(mask.at<uint8_t>(y, x)));
    }
  }
  const auto counts = maskCounts(mask);
  EXPECT_EQ(counts[0], std::make_pair(std::string("tissue"), 128LL));
  EXPECT_EQ(maskReasonLegend().substr(0, 21), "0 tissue, 1 no_data, ");
}

TEST(TissueMask, FitQualityCriteria) {
  // Hand-made maps on a plain tissue-like cube: only THb and the residual decide.
  std::vector<cv::Mat> planes;
  const float r[5] = {0.2f, 0.15f, 0.17f, 0.15f, 0.4f};
  for (float v : r) planes.emplace_back(1, 4, CV_32F, cv::Scalar(v));
  std::vector<spectral::Band> bands;
  for (double w : kBands) bands.push_back({w, 7.0, 0.0, 1.0});
  auto cube = spectral::SpectralCube::create(planes, bands, {}, spectral::CubeQuantity::Reflectance).value();
  OximetryMaps maps;
  maps.sto2 = cv::Mat(1, 4, CV_32F, cv::Scalar(0.6));
  maps.quality = cv::Mat(1, 4, CV_8UC1, cv::Scalar(0));
  maps.thb = (cv::Mat_<float>(1, 4) << 6.0f, 0.3f, 6.0f, 6.0f);
  maps.residual = (cv::Mat_<float>(1, 4) << 0.2f, 0.2f, 0.9f, 0.2f);
  maps.quality.at<uint8_t>(0, 3) = spectral::kQualityWhiteTooDark;
  TissueMaskOptions per_pixel;
  per_pixel.window_px = 1;
  const cv::Mat mask = tissueMask(maps, cube, {0, 1, 2, 3, 4}, per_pixel);
  EXPECT_EQ(mask.at<uint8_t>(0, 0), code(MaskReason::kTissue));
  EXPECT_EQ(mask.at<uint8_t>(0, 1), code(MaskReason::kNoHaemoglobin));
  EXPECT_EQ(mask.at<uint8_t>(0, 2), code(MaskReason::kPoorFit));
  EXPECT_EQ(mask.at<uint8_t>(0, 3), code(MaskReason::kNoData));
}

// The criteria are decided on 3 × 3 means: one pixel whose noise fitted no haemoglobin inside tissue stays
// shown, a 3 × 3 patch of it does not; a calibration flag masks its own pixel only.
TEST(TissueMask, WindowIgnoresSinglePixelNoise) {
  std::vector<cv::Mat> planes;
  const float r[5] = {0.2f, 0.15f, 0.17f, 0.15f, 0.4f};
  for (float v : r) planes.emplace_back(9, 12, CV_32F, cv::Scalar(v));
  std::vector<spectral::Band> bands;
  for (double w : kBands) bands.push_back({w, 7.0, 0.0, 1.0});
  auto cube = spectral::SpectralCube::create(planes, bands, {}, spectral::CubeQuantity::Reflectance).value();
  OximetryMaps maps;
  maps.sto2 = cv::Mat(9, 12, CV_32F, cv::Scalar(0.6));
  maps.quality = cv::Mat(9, 12, CV_8UC1, cv::Scalar(0));
  maps.thb = cv::Mat(9, 12, CV_32F, cv::Scalar(6.0));
  maps.residual = cv::Mat(9, 12, CV_32F, cv::Scalar(0.2));
  maps.thb.at<float>(4, 2) = 0.3f;             // one pixel: mean 5.4 µM·cm
  maps.thb(cv::Rect(7, 3, 3, 3)).setTo(0.3f);  // a patch: its centre's mean is 0.3
  maps.quality.at<uint8_t>(1, 1) = spectral::kQualitySaturated;
  const cv::Mat mask = tissueMask(maps, cube, {0, 1, 2, 3, 4});
  EXPECT_EQ(mask.at<uint8_t>(4, 2), code(MaskReason::kTissue));
  EXPECT_EQ(mask.at<uint8_t>(4, 8), code(MaskReason::kNoHaemoglobin));
  EXPECT_EQ(mask.at<uint8_t>(1, 1), code(MaskReason::kSaturated));
  EXPECT_EQ(mask.at<uint8_t>(1, 2), code(MaskReason::kTissue));
  TissueMaskOptions per_pixel;
  per_pixel.window_px = 1;
  EXPECT_EQ(tissueMask(maps, cube, {0, 1, 2, 3, 4}, per_pixel).at<uint8_t>(4, 2),
            code(MaskReason::kNoHaemoglobin));
}

// A step from 40 to 90 % at x = 100 with white noise of SD 10 pp, and a masked block holding nonsense.
TEST(RegulariseSto2, NoiseFallsAndTheEdgeWidensAsTheGaussianPredicts) {
  const int W = 200, H = 400;
  const double sd = 0.10, sigma = 3.0;
  std::mt19937_64 rng(11);
  std::normal_distribution<float> noise(0.0f, static_cast<float>(sd));
  cv::Mat s(H, W, CV_32F), mask(H, W, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) s.at<float>(y, x) = (x < 100 ? 0.4f : 0.9f) + noise(rng);
  const cv::Rect masked(0, 0, W, 40);
  s(masked).setTo(5.0f);
  mask(masked).setTo(code(MaskReason::kNoHaemoglobin));
  const cv::Mat out = regulariseSto2(s, mask, sigma);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < W; ++x) ASSERT_TRUE(std::isnan(out.at<float>(y, x)));
  // Noise in a flat area away from the edge and the mask: white noise through a normalised 2-D Gaussian
  // keeps SD / (2√π σ) (the discrete kernel's Σw² differs from the continuous one by < 1 % at σ = 3).
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int y = 60; y < H - 20; ++y) {
    for (int x = 20; x < 80; ++x) {
      const double v = out.at<float>(y, x) - 0.4;
      sum += v;
      sum2 += v * v;
      ++n;
    }
  }
  const double measured_sd = std::sqrt(sum2 / n - (sum / n) * (sum / n));
  EXPECT_NEAR(measured_sd, sd / (2.0 * std::sqrt(M_PI) * sigma), 0.1 * sd / (2.0 * std::sqrt(M_PI) * sigma));
  // Next to the mask the values stay the tissue's: the masked 5.0 never leaks in. A leak of 1 % of the
  // kernel's weight would add 0.046; the row's noise is ≤ 0.013 per pixel (half a kernel: √2 × the SD above).
  double edge_row = 0;
  for (int x = 20; x < 80; ++x) edge_row += out.at<float>(40, x) / 60.0;
  EXPECT_NEAR(edge_row, 0.4, 0.02);
  // Edge: the row-averaged profile's 10–90 % width is 2·1.2816 σ for a Gaussian-blurred step.
  std::vector<double> profile(W, 0.0);
  for (int y = 60; y < H; ++y)
    for (int x = 0; x < W; ++x) profile[x] += (out.at<float>(y, x) - 0.4) / 0.5 / (H - 60);
  double x10 = -1, x90 = -1;
  for (int x = 1; x < W; ++x) {
    if (x10 < 0 && profile[x] >= 0.1) x10 = x - 1 + (0.1 - profile[x - 1]) / (profile[x] - profile[x - 1]);
    if (x90 < 0 && profile[x] >= 0.9) x90 = x - 1 + (0.9 - profile[x - 1]) / (profile[x] - profile[x - 1]);
  }
  EXPECT_NEAR(x90 - x10, 2.0 * 1.2816 * sigma, 0.1 * sigma);
  // σ = 0: the masked per-pixel map, unchanged.
  const cv::Mat raw = regulariseSto2(s, mask, 0.0);
  EXPECT_EQ(raw.at<float>(100, 50), s.at<float>(100, 50));
  EXPECT_TRUE(std::isnan(raw.at<float>(10, 50)));
}

}  // namespace
}  // namespace mvhsi::oximetry
