// SPDX-License-Identifier: Apache-2.0
// computeOximetry (the vectorised float kernel) against the double-precision per-pixel fit, masks, summaries.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/oximetry/oximetry.h"
#include "core/spectral/reflectance.h"
#include "tests/core/oximetry/forward_model.h"

namespace mvhsi::oximetry {
namespace {

using ::testing::HasSubstr;

const std::vector<double> kDefaultSet = {520, 540, 560, 576, 600};

// A W×H reflectance cube whose row y has StO2 = y/(H−1), random tissue parameters per pixel, noise 1/snr.
struct SyntheticCube {
  spectral::SpectralCube cube;
  cv::Mat truth;  // CV_64F StO2
};

SyntheticCube makeCube(int W, int H, double fwhm, double snr, uint64_t seed,
                       const std::vector<double>& wl = kDefaultSet) {
  const auto table = spectral::ExtinctionTable::prahl();
  const mvhsi::testing::ForwardModel fm(wl, std::vector<double>(wl.size(), fwhm), table);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<cv::Mat> planes;
  for (size_t k = 0; k < wl.size(); ++k) planes.emplace_back(H, W, CV_32F);
  SyntheticCube out;
  out.truth.create(H, W, CV_64F);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const double s = H > 1 ? static_cast<double>(y) / (H - 1) : 0.5;
      const auto R = fm.reflectance(mvhsi::testing::drawSample(rng, s));
      for (size_t k = 0; k < wl.size(); ++k) {
        planes[k].at<float>(y, x) = static_cast<float>(R[k] * (1.0 + (snr > 0 ? noise(rng) / snr : 0.0)));
      }
      out.truth.at<double>(y, x) = s;
    }
  }
  std::vector<spectral::Band> bands;
  for (double w : wl) bands.push_back({w, fwhm, 0.0, 1.0});
  out.cube = spectral::SpectralCube::create(planes, bands, {}, spectral::CubeQuantity::Reflectance).value();
  return out;
}

// The float kernel reproduces the double fit. Bound: float32 log2 and sums err by ~1e-6 OD on A; StO2 moves
// by ~5 per OD (SD 0.022 at δA = 1/(100·ln10) = 4.3 mOD), so ~5e-6, well inside 1e-4 (0.01 pp). The residual
// layer is looser (2e-3) because ‖r‖² = ‖y‖² − c·s cancels in float when the fit is good.
TEST(OximetryMaps, FloatKernelMatchesDoubleFit) {
  const auto table = spectral::ExtinctionTable::prahl();
  for (Method method : {Method::WideGap, Method::Unmix}) {
    for (const auto& wl : {kDefaultSet, std::vector<double>{510, 528, 544, 560, 576, 592, 610}}) {
      ModelOptions o;
      o.method = method;
      const auto syn = makeCube(157, 33, 7.0, 30.0, 4, wl);  // width not a multiple of the block size
      auto model = OximetryModel::forCube(syn.cube, table, o);
      ASSERT_TRUE(model.ok()) << model.status();
      auto maps = computeOximetry(syn.cube, {}, *model);
      ASSERT_TRUE(maps.ok()) << maps.status();
      int compared = 0;
      for (int y = 0; y < syn.cube.height(); ++y) {
        for (int x = 0; x < syn.cube.width(); ++x) {
          std::vector<double> R;
          for (int k = 0; k < syn.cube.bandCount(); ++k) R.push_back(syn.cube.plane(k).at<float>(y, x));
          const auto fit = model->fitReflectance(R.data());
          const float s = maps->sto2.at<float>(y, x);
          if (fit.valid && fit.thb > 2e-7) {  // away from the validity threshold (1e-7 M·cm)
            ASSERT_TRUE(std::isfinite(s)) << x << "," << y;
            ASSERT_NEAR(s, fit.sto2, 1e-4) << methodName(method) << " at " << x << "," << y;
            ASSERT_NEAR(maps->thb.at<float>(y, x), fit.thb * 1e6, 1e-3 * fit.thb * 1e6 + 1e-3);
            ASSERT_NEAR(maps->residual.at<float>(y, x), fit.residual, 2e-3);
            ++compared;
          }
          if (!fit.valid) {
            ASSERT_TRUE(std::isnan(s));
            ASSERT_EQ(maps->quality.at<uint8_t>(y, x), spectral::kQualityFitInvalid);
          }
        }
      }
      EXPECT_GT(compared, syn.cube.width() * syn.cube.height() * 95 / 100);
    }
  }
}

TEST(OximetryMaps, QualityFlagsPropagateAndMaskedPixelsAreNaN) {
  const auto table = spectral::ExtinctionTable::prahl();
  auto syn = makeCube(20, 11, 7.0, 0.0, 8);
  syn.cube.mutablePlane(2).at<float>(3, 4) = -0.01f;                            // R < 0
  syn.cube.mutablePlane(0).at<float>(5, 6) = std::nanf("");                     // not a number
  for (int k = 0; k < 5; ++k) syn.cube.mutablePlane(k).at<float>(7, 8) = 0.8f;  // white paper: no blood
  cv::Mat q = cv::Mat::zeros(syn.cube.size(), CV_8U);
  q.at<uint8_t>(9, 10) = spectral::kQualitySaturated;
  auto model = OximetryModel::forCube(syn.cube, table);
  ASSERT_TRUE(model.ok());
  auto maps = computeOximetry(syn.cube, q, *model);
  ASSERT_TRUE(maps.ok()) << maps.status();
  EXPECT_EQ(maps->quality.at<uint8_t>(3, 4), spectral::kQualityNonPositive);
  EXPECT_EQ(maps->quality.at<uint8_t>(5, 6), spectral::kQualityNonFinite);
  EXPECT_EQ(maps->quality.at<uint8_t>(7, 8), spectral::kQualityFitInvalid);
  EXPECT_EQ(maps->quality.at<uint8_t>(9, 10), spectral::kQualitySaturated);
  for (auto [y, x] : {std::pair{3, 4}, {5, 6}, {7, 8}, {9, 10}}) {
    EXPECT_TRUE(std::isnan(maps->sto2.at<float>(y, x)));
    EXPECT_TRUE(std::isnan(maps->thb.at<float>(y, x)));
  }
  EXPECT_EQ(cv::countNonZero(maps->quality), 4);
  // Noise free, 7 nm: every other pixel within the passband nonlinearity (< 1.5 pp worst case, 0.26 RMS).
  double worst = 0.0;
  for (int y = 0; y < 11; ++y) {
    for (int x = 0; x < 20; ++x) {
      if (maps->quality.at<uint8_t>(y, x) == 0) {
        worst = std::max(worst, std::abs(maps->sto2.at<float>(y, x) - syn.truth.at<double>(y, x)));
      }
    }
  }
  EXPECT_LT(worst, 0.015);

  const auto sum = summarizeMaps(*maps);
  EXPECT_EQ(sum.pixels, 220);
  EXPECT_EQ(sum.valid_pixels, 216);
  EXPECT_NEAR(sum.valid_fraction, 216.0 / 220.0, 1e-12);
  EXPECT_NEAR(sum.mean_sto2, 0.5, 0.01);  // rows sweep 0..1 evenly; 4 missing pixels shift it < 0.01
  cv::Mat roi = cv::Mat::zeros(syn.cube.size(), CV_8U);
  roi.row(10).setTo(1);  // the StO2 = 100 % row
  const auto top = summarizeMaps(*maps, roi);
  EXPECT_EQ(top.pixels, 20);
  EXPECT_NEAR(top.mean_sto2, 1.0, 0.015);
  EXPECT_LT(top.sd_sto2, 0.01);
}

TEST(OximetryMaps, PicksTheFitBandsOutOfAWiderCube) {
  // A 400–700 nm cube every 10 nm (like a foreign ENVI file): only 500–620 are used, others may be anything.
  std::vector<double> wl;
  for (double w = 400; w <= 700; w += 10) wl.push_back(w);
  auto syn = makeCube(9, 6, 2.0, 0.0, 2, wl);
  for (int k = 0; k < syn.cube.bandCount(); ++k) {
    if (wl[static_cast<size_t>(k)] < 500 || wl[static_cast<size_t>(k)] > 620)
      syn.cube.mutablePlane(k).setTo(-1.0f);
  }
  const auto table = spectral::ExtinctionTable::prahl();
  auto model = OximetryModel::forCube(syn.cube, table);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->bandCount(), 13);
  auto maps = computeOximetry(syn.cube, {}, *model);
  ASSERT_TRUE(maps.ok());
  EXPECT_EQ(cv::countNonZero(maps->quality), 0);
  EXPECT_NEAR(maps->sto2.at<float>(5, 3), 1.0, 0.01);

  // Out of range: a NIR-only cube says which bands it has and what to do.
  spectral::SpectralCube nir = spectral::SpectralCube::create({cv::Mat(2, 2, CV_32F, cv::Scalar(0.5)),
                                                               cv::Mat(2, 2, CV_32F, cv::Scalar(0.5))},
                                                              {{700, 10, 0, 1}, {750, 10, 0, 1}})
                                   .value();
  auto bad = OximetryModel::forCube(nir, table);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(messageOf(bad.status()), HasSubstr("0 of the cube's bands lie in the fit range 500–620 nm"));
  EXPECT_THAT(messageOf(bad.status()), HasSubstr("700, 750"));
  // A model for one cube refuses another.
  auto other = makeCube(4, 4, 7.0, 0.0, 1, {521, 541, 561, 577, 603});
  EXPECT_FALSE(computeOximetry(other.cube, {}, *model).ok());
}

}  // namespace
}  // namespace mvhsi::oximetry
