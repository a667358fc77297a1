// SPDX-License-Identifier: Apache-2.0
// The paper's NCC matcher on synthetic pairs with known disparity: sub-pixel precision, no pixel-locking,
// occlusions and textureless regions rejected, uniqueness, photometric invariance, and agreement with a
// brute-force double-precision ZNCC.
#include "core/stereo/ncc_matcher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "tests/core/stereo/stereo_test_util.h"

namespace mvhsi::stereo {
namespace {

using testing::interiorMask;
using testing::matchOrDie;
using testing::render;
using testing::stats;

using testing::smallSensor;

MatchParams params64() {
  MatchParams p;
  p.num_disparities = 64;
  p.window = 15;
  return p;
}

// Fraction of `mask` pixels that are valid.
double validFraction(const DisparityMap& m, const cv::Mat& mask) {
  const double n = cv::countNonZero(mask);
  return n > 0 ? cv::countNonZero(m.valid & mask) / n : std::numeric_limits<double>::quiet_NaN();
}

// Expected RMS sub-pixel error of a 15×15 window matcher on a rendered pair, from physics:
//  - geometry: the window model error of the surface (slope and curvature; windowModelErrorRms);
//  - noise: σ_d = √2·σ_n/(√N·g_rms) (noiseLimitedPrecisionPx), ≈ 0.01 px for this texture and sensor;
//  - sub-pixel fit bias on a band-limited peak: ≤ 0.02 px allowed (the no-pixel-locking test bounds the
//    Gaussian fit's bias by 0.01 px per fractional bin).
// Independent terms add in quadrature; 25 % on top covers second-order effects the first-order model
// leaves out (foreshortening of the right texture, NCC vs gradient-energy weighting).
double expectedRmsPx(const SyntheticPair& pair, const SyntheticSensor& sensor, const MatchParams& p,
                     const cv::Mat& mask, double* geometry = nullptr, double* noise = nullptr) {
  const double g = testing::windowModelErrorRms(pair, p.window, mask);
  const double n = testing::noiseLimitedPrecisionPx(pair.left, testing::sensorSigma(sensor), p.window);
  if (geometry) *geometry = g;
  if (noise) *noise = n;
  constexpr double kFitBias = 0.02;
  return 1.25 * std::sqrt(g * g + n * n + kFitBias * kFitBias);
}

TEST(NccMatcher, SubPixelPrecisionOnGentlySlantedPlaneIsNoiseLimited) {
  const SyntheticSensor sensor = smallSensor();
  // 0.013 px/px and 0.007 px/px sweep the disparity over ~6 px, so every fractional offset occurs.
  const SyntheticPair pair = render(planeScene(20.0, 0.013, 0.007), sensor);
  NccMatcher ncc;
  const MatchParams p = params64();
  const DisparityMap m = matchOrDie(ncc, pair.left, pair.right, p);
  const cv::Mat mask = interiorMask(pair, p);
  const auto s = stats(m, pair, mask);
  double geometry = 0, noise = 0;
  const double expected = expectedRmsPx(pair, sensor, p, mask, &geometry, &noise);
  ASSERT_LT(noise, 0.02) << "test premise: the texture must make the noise term small";
  EXPECT_LT(s.rms_inlier_px, expected) << "geometry " << geometry << " px, noise " << noise << " px";
  // The paper-level requirement: a gently slanted textured plane to well under a tenth of a pixel.
  EXPECT_LT(s.rms_inlier_px, 0.05);
  EXPECT_LT(std::abs(s.mean_error_px), 0.01) << "a plane must not be biased";
  EXPECT_LT(s.bad_05px, 0.001);
  // Every interior pixel of a textured plane has one clear peak; a few may fail the cross-check on near-ties.
  EXPECT_GT(s.density, 0.99);
}

TEST(NccMatcher, SlantedPlaneStaysWithinWindowModelBudget) {
  const SyntheticSensor sensor = smallSensor();
  const SyntheticPair pair = render(planeScene(12.0, 0.05, 0.02), sensor);
  NccMatcher ncc;
  const MatchParams p = params64();
  const cv::Mat mask = interiorMask(pair, p);
  const auto s = stats(matchOrDie(ncc, pair.left, pair.right, p), pair, mask);
  double geometry = 0, noise = 0;
  const double expected = expectedRmsPx(pair, sensor, p, mask, &geometry, &noise);
  // A 0.054 px/px slope makes the window model error dominate (≈ 0.04 px: the texture's gradient energy is
  // not centred in every window); foreshortening is symmetric about the centre, so no bias.
  EXPECT_LT(s.rms_inlier_px, expected) << "geometry " << geometry << " px, noise " << noise << " px";
  EXPECT_LT(s.rms_inlier_px, 0.1);
  EXPECT_LT(std::abs(s.mean_error_px), 0.01);
  EXPECT_LT(s.bad_1px, 0.001);
  EXPECT_GT(s.density, 0.98);
}

TEST(NccMatcher, NoPixelLockingFractionalPartsAreUniform) {
  const SyntheticPair pair = render(planeScene(20.0, 0.013, 0.007), smallSensor());
  const MatchParams p = params64();
  const cv::Mat mask = interiorMask(pair, p);
  struct Histograms {
    double max_bin_deviation = 0;  // |bin/expected − 1|, estimated fractional parts
    double max_bin_bias = 0;       // |mean error| per bin of the true fractional part
  };
  const auto measure = [&](SubpixelFit fit) {
    NccMatcher ncc(NccOptions{fit});
    const DisparityMap m = matchOrDie(ncc, pair.left, pair.right, p);
    constexpr int kBins = 10;
    double est[kBins] = {}, err[kBins] = {}, cnt[kBins] = {}, n = 0;
    for (int y = 0; y < mask.rows; ++y) {
      for (int x = 0; x < mask.cols; ++x) {
        const float d = m.disparity.at<float>(y, x), t = pair.disparity.at<float>(y, x);
        if (!mask.at<std::uint8_t>(y, x) || !std::isfinite(d)) continue;
        est[std::min(kBins - 1, static_cast<int>((d - std::floor(d)) * kBins))] += 1;
        const int tb = std::min(kBins - 1, static_cast<int>((t - std::floor(t)) * kBins));
        err[tb] += d - t;
        cnt[tb] += 1;
        n += 1;
      }
    }
    Histograms h;
    for (int b = 0; b < kBins; ++b) {
      h.max_bin_deviation = std::max(h.max_bin_deviation, std::abs(est[b] / (n / kBins) - 1.0));
      if (cnt[b] > 0) h.max_bin_bias = std::max(h.max_bin_bias, std::abs(err[b] / cnt[b]));
    }
    return h;
  };
  // ~6·10⁴ estimates; the true fractional parts are uniform to ~±2 % per bin (≥ 5 disparity periods over
  // the plane), sampling noise of a bin is ~±1.3 % (fewer independent samples: windows overlap), so an
  // unbiased estimator stays within ±8 %. Pixel-locking of the parabola on a ~1 px wide NCC peak moves
  // bins by ±15 % (its bias is ±0.02…0.03 px); the bound on the per-bin bias, 0.01 px, is a third of that.
  const Histograms gaussian = measure(SubpixelFit::kGaussian);
  EXPECT_LT(gaussian.max_bin_deviation, 0.08);
  EXPECT_LT(gaussian.max_bin_bias, 0.01);
  // The same test detects locking: the plain parabola fails it.
  const Histograms parabola = measure(SubpixelFit::kParabola);
  EXPECT_GT(parabola.max_bin_deviation, 0.08);
  EXPECT_GT(parabola.max_bin_bias, 0.01);
}

TEST(NccMatcher, SmoothCurvedSurface) {
  // d = 30 + 4·sin(2πx/160)·cos(2πy/160): slope ≤ 0.16 px/px, curvature ≤ 4·(2π/160)² ≈ 0.006 px/px².
  const SyntheticSensor sensor = smallSensor();
  const SyntheticPair pair = render(sinusoidScene(30.0, 4.0, 160.0), sensor);
  NccMatcher ncc;
  const MatchParams p = params64();
  const cv::Mat mask = interiorMask(pair, p);
  const auto s = stats(matchOrDie(ncc, pair.left, pair.right, p), pair, mask);
  double geometry = 0, noise = 0;
  const double expected = expectedRmsPx(pair, sensor, p, mask, &geometry, &noise);
  // Here the window model error is ≈ 0.1 px: curvature biases the window mean by (r(r+1)/6)·∇²d (up to
  // 0.11 px at the crests) and the slope adds the texture-centroid term.
  EXPECT_LT(s.rms_inlier_px, expected) << "geometry " << geometry << " px, noise " << noise << " px";
  EXPECT_LT(s.bad_1px, 0.002);
  EXPECT_GT(s.density, 0.98);
}

TEST(NccMatcher, CrossCheckMarksOccludedBand) {
  // Background at 10 px, a box at 30 px in front: the 20 px band left of the box is hidden in the right view.
  const cv::Rect2d box(150, 60, 100, 120);
  const SyntheticPair pair = render(stepScene(10.0, 30.0, box), smallSensor());
  MatchParams p = params64();
  const int r = p.window / 2;
  // The band proper, away from the box's top and bottom edges (where windows see both surfaces vertically).
  cv::Mat band(pair.disparity.size(), CV_8U, cv::Scalar(0));
  band(cv::Rect(130, 60 + r, 20, 120 - 2 * r)).setTo(255);
  ASSERT_EQ(cv::countNonZero(band & pair.occluded), cv::countNonZero(band)) << "the truth must agree";

  NccMatcher ncc;
  const DisparityMap checked = matchOrDie(ncc, pair.left, pair.right, p);
  p.cross_check = false;
  const DisparityMap unchecked = matchOrDie(ncc, pair.left, pair.right, p);
  // An occluded window has no true match; its best match elsewhere is also claimed by the right pixel it
  // lands on only by accident (the right pixel has its own, stronger, true match), so the check rejects
  // nearly all of the band. Within r px of the band's right end the window already covers mostly box
  // texture and follows the box (the usual foreground fattening), and there the check passes: r/20 of the
  // band ≈ 35 % at most. Bound: ≥ 60 % invalid with the check; without it a window matcher answers
  // everywhere except where its best candidate happens to lie on the range boundary.
  EXPECT_GT(1.0 - validFraction(checked, band), 0.60);
  EXPECT_GT(validFraction(unchecked, band), 0.95);
  // Pixels whose left window sees only the band are rejected almost entirely.
  cv::Mat core(pair.disparity.size(), CV_8U, cv::Scalar(0));
  core(cv::Rect(130, 60 + r, 20 - r, 120 - 2 * r)).setTo(255);
  EXPECT_GT(1.0 - validFraction(checked, core), 0.90);
  // Visible pixels away from the discontinuities stay valid and accurate.
  const auto s = stats(checked, pair, interiorMask(pair, p, r + 1));
  EXPECT_GT(s.density, 0.98);
  EXPECT_LT(s.rms_inlier_px, 0.05);
  EXPECT_LT(s.bad_1px, 0.001);
}

TEST(NccMatcher, MinTextureRejectsTexturelessRegions) {
  std::vector<SyntheticSurface> scene = planeScene(20.0, 0.0, 0.0);
  SyntheticSurface flat;
  flat.disparity = [](double, double) { return 20.0; };
  flat.covers = [](double x, double y) { return x >= 120 && x < 220 && y >= 70 && y < 170; };
  flat.contrast = 0.0;
  scene.push_back(flat);
  // Make the flat patch win: same disparity, so bump it by a hair.
  scene.back().disparity = [](double, double) { return 20.0 + 1e-6; };
  const SyntheticSensor sensor = smallSensor();
  const SyntheticPair pair = render(scene, sensor);
  MatchParams p = params64();
  const int r = p.window / 2;
  cv::Mat patch(pair.disparity.size(), CV_8U, cv::Scalar(0));
  patch(cv::Rect(120 + r, 70 + r, 100 - 2 * r, 100 - 2 * r)).setTo(255);
  cv::Mat textured = interiorMask(pair, p);
  textured(cv::Rect(120 - r, 70 - r, 100 + 2 * r, 100 + 2 * r)).setTo(0);

  // Inside the patch only sensor noise varies (σ ≈ 1.1 grey levels); the texture's window σ is ~10× more.
  // A threshold of 4 levels sits > 3σ_n above the noise (window σ of pure noise scatters by σ_n/√(2N) only).
  p.min_texture = 4.0;
  NccMatcher ncc;
  const DisparityMap m = matchOrDie(ncc, pair.left, pair.right, p);
  EXPECT_LT(validFraction(m, patch), 0.01);
  EXPECT_GT(validFraction(m, textured), 0.98);
  // Without the threshold, noise-on-noise NCC peaks pass the cross-check by chance (~3 in 64 disparities),
  // so the threshold is what removes them.
  p.min_texture = 0.0;
  EXPECT_GT(validFraction(matchOrDie(ncc, pair.left, pair.right, p), patch), 0.01);
}

TEST(NccMatcher, UniquenessRejectsRepetitiveTexture) {
  std::vector<SyntheticSurface> stripes = planeScene(20.0, 0.0, 0.0);
  stripes[0].stripe_period_px = 8.0;  // 8 equally good matches in a 64 px range
  MatchParams p = params64();
  p.uniqueness_ratio = 0.05;  // the second-best NCC (outside ±1 px) must stay below 95 % of the best
  NccMatcher ncc;
  const SyntheticPair rep = render(stripes, smallSensor());
  // Stripes: the NCC 8 px away equals the best up to noise (≈ 0.01), far above 95 % of it.
  EXPECT_LT(validFraction(matchOrDie(ncc, rep.left, rep.right, p), interiorMask(rep, p)), 0.01);
  // Natural texture: the NCC ≥ 2 px from the peak is ≲ 0.7 while the best is ≈ 0.99, so uniqueness costs
  // nothing there.
  const SyntheticPair tex = render(planeScene(20.0, 0.0, 0.0), smallSensor());
  EXPECT_GT(validFraction(matchOrDie(ncc, tex.left, tex.right, p), interiorMask(tex, p)), 0.98);
  // Without the test the stripes are matched to an arbitrary period.
  p.uniqueness_ratio = 0.0;
  EXPECT_GT(validFraction(matchOrDie(ncc, rep.left, rep.right, p), interiorMask(rep, p)), 0.1);
}

TEST(NccMatcher, InvariantToGainAndOffsetBetweenImages) {
  SyntheticSensor sensor = smallSensor();
  sensor.depth = CV_32F;  // no quantisation, so the affine change is exact
  const SyntheticPair pair = render(planeScene(20.0, 0.013, 0.007), sensor);
  const MatchParams p = params64();
  NccMatcher ncc;
  const DisparityMap ref = matchOrDie(ncc, pair.left, pair.right, p);
  cv::Mat changed;
  pair.right.convertTo(changed, CV_32F, 0.6, 40.0);  // darker, lifted right camera
  const DisparityMap m = matchOrDie(ncc, pair.left, changed, p);
  // ZNCC is exactly invariant; only float rounding of the normalisation differs (≲ 1e-6 relative).
  cv::Mat diff;
  cv::absdiff(ref.disparity, m.disparity, diff);
  double max_diff = 0;
  cv::minMaxIdx(diff, nullptr, &max_diff, nullptr, nullptr, ref.valid & m.valid);
  EXPECT_LT(max_diff, 1e-3);
  EXPECT_GT(cv::countNonZero(ref.valid == m.valid) / static_cast<double>(ref.valid.total()), 0.999);

  // The same through the sensor (gain/offset before noise and 8-bit quantisation): accuracy unchanged.
  SyntheticSensor dim = smallSensor();
  dim.right_gain = 0.6;
  dim.right_offset = 40.0;
  const SyntheticPair dp = render(planeScene(20.0, 0.013, 0.007), dim);
  const auto s = stats(matchOrDie(ncc, dp.left, dp.right, p), dp, interiorMask(dp, p));
  EXPECT_LT(s.rms_inlier_px, 0.05);
  EXPECT_GT(s.density, 0.99);
}

TEST(NccMatcher, SameResultForEightSixteenBitAndFloatInput) {
  const SyntheticPair pair = render(planeScene(20.0, 0.013, 0.007), smallSensor());
  const MatchParams p = params64();
  NccMatcher ncc;
  const DisparityMap ref = matchOrDie(ncc, pair.left, pair.right, p);
  for (int depth : {CV_16U, CV_32F}) {
    cv::Mat l, r;
    const double scale = depth == CV_16U ? 257.0 : 1.0 / 255.0;  // full 16-bit range / unit float range
    pair.left.convertTo(l, depth, scale);
    pair.right.convertTo(r, depth, scale);
    const DisparityMap m = matchOrDie(ncc, l, r, p);
    cv::Mat diff;
    cv::absdiff(ref.disparity, m.disparity, diff);
    double max_diff = 0;
    cv::minMaxIdx(diff, nullptr, &max_diff, nullptr, nullptr, ref.valid & m.valid);
    EXPECT_LT(max_diff, 1e-3) << "depth " << depth;
    EXPECT_GT(cv::countNonZero(ref.valid == m.valid) / static_cast<double>(ref.valid.total()), 0.999);
  }
}

// Every vectorised kernel against the generic one, on the same pair and parameters. FMA contraction changes
// rounding only (~1e-6 of the scores): decisions flip only on exact near-ties. A kernel this CPU cannot run
// is skipped (the generic kernel's own checks still run).
class FastKernel : public ::testing::TestWithParam<NccKernel> {
 protected:
  void expectAgreement(const SyntheticPair& pair, const MatchParams& p, const DisparityMap& ref,
                       bool compare_values) {
    if (!nccKernelSupported(GetParam())) GTEST_SKIP() << "this CPU cannot run the kernel";
    NccMatcher fast(NccOptions{SubpixelFit::kGaussian, GetParam()});
    const DisparityMap m = matchOrDie(fast, pair.left, pair.right, p);
    if (compare_values) {
      cv::Mat diff;
      cv::absdiff(ref.disparity, m.disparity, diff);
      double max_diff = 0;
      cv::minMaxIdx(diff, nullptr, &max_diff, nullptr, nullptr, ref.valid & m.valid);
      EXPECT_LT(max_diff, 1e-3);
    }
    EXPECT_GT(cv::countNonZero(ref.valid == m.valid) / static_cast<double>(ref.valid.total()), 0.999);
  }
};

TEST_P(FastKernel, AgreesWithTheGenericKernelOnAStepScene) {
  const SyntheticPair pair = render(stepScene(10.0, 30.0, cv::Rect2d(150, 60, 100, 120)), smallSensor());
  MatchParams p = params64();
  p.uniqueness_ratio = 0.02;
  NccMatcher generic(NccOptions{SubpixelFit::kGaussian, NccKernel::kGeneric});
  const DisparityMap ref = matchOrDie(generic, pair.left, pair.right, p);
  expectAgreement(pair, p, ref, true);
}

TEST_P(FastKernel, AgreesWithTheGenericKernelOnALargeDisparityRange) {
  // 320 disparities (more index bits in the packed argmax, long right-best diagonals): every kernel must
  // still find the plane and agree with the others.
  SyntheticSensor sensor;
  sensor.size = {720, 96};
  const SyntheticPair pair = render(planeScene(150.4, 0.01, 0.0), sensor);
  MatchParams p;
  p.num_disparities = 320;
  p.window = 11;
  NccMatcher generic(NccOptions{SubpixelFit::kGaussian, NccKernel::kGeneric});
  const DisparityMap ref = matchOrDie(generic, pair.left, pair.right, p);
  const auto s = stats(ref, pair, interiorMask(pair, p));
  EXPECT_GT(s.density, 0.97);
  EXPECT_LT(s.bad_05px, 0.001);
  expectAgreement(pair, p, ref, false);
}

INSTANTIATE_TEST_SUITE_P(NccMatcher, FastKernel, ::testing::Values(NccKernel::kAvx2, NccKernel::kAvx512),
                         [](const ::testing::TestParamInfo<NccKernel>& info) {
                           return info.param == NccKernel::kAvx2 ? std::string("avx2")
                                                                 : std::string("avx512");
                         });

// Brute-force ZNCC in double with the matcher's conventions (rows reflected at the top/bottom).
struct Reference {
  cv::Mat best;        // CV_32S best index per left pixel, −1 none
  cv::Mat best_score;  // CV_64F
  cv::Mat right_best;  // CV_32S best index per right pixel, −1 none
};

Reference bruteForce(const cv::Mat& l8, const cv::Mat& r8, const MatchParams& p) {
  cv::Mat l, r;
  l8.convertTo(l, CV_64F);
  r8.convertTo(r, CV_64F);
  const int W = l.cols, H = l.rows, rad = p.window / 2, D = p.num_disparities;
  const auto row = [H](int y) { return y < 0 ? -y : (y >= H ? 2 * H - 2 - y : y); };
  const auto ncc = [&](int y, int x, int xr) {
    double sl = 0, sr = 0, sll = 0, srr = 0, slr = 0;
    const double n = static_cast<double>(p.window) * p.window;
    for (int dy = -rad; dy <= rad; ++dy) {
      for (int dx = -rad; dx <= rad; ++dx) {
        const double a = l.at<double>(row(y + dy), x + dx), b = r.at<double>(row(y + dy), xr + dx);
        sl += a, sr += b, sll += a * a, srr += b * b, slr += a * b;
      }
    }
    const double cov = slr / n - sl * sr / (n * n);
    const double vl = sll / n - sl * sl / (n * n), vr = srr / n - sr * sr / (n * n);
    return (vl > 0 && vr > 0) ? cov / std::sqrt(vl * vr) : std::numeric_limits<double>::quiet_NaN();
  };
  Reference ref;
  ref.best = cv::Mat(H, W, CV_32S, cv::Scalar(-1));
  ref.best_score = cv::Mat(H, W, CV_64F, cv::Scalar(-2));
  ref.right_best = cv::Mat(H, W, CV_32S, cv::Scalar(-1));
  cv::Mat right_score(H, W, CV_64F, cv::Scalar(-2));
  for (int y = 0; y < H; ++y) {
    for (int x = rad; x < W - rad; ++x) {
      for (int j = 0; j < D; ++j) {
        const int xr = x - (p.min_disparity + j);
        if (xr < rad || xr >= W - rad) continue;
        const double c = ncc(y, x, xr);
        if (!(c == c)) continue;
        if (c > ref.best_score.at<double>(y, x))
          ref.best_score.at<double>(y, x) = c, ref.best.at<int>(y, x) = j;
        if (c > right_score.at<double>(y, xr))
          right_score.at<double>(y, xr) = c, ref.right_best.at<int>(y, xr) = j;
      }
    }
  }
  return ref;
}

TEST(NccMatcher, MatchesBruteForceZnccAndCrossCheck) {
  SyntheticSensor sensor;
  sensor.size = {96, 64};
  const SyntheticPair pair = render(stepScene(6.0, 14.0, cv::Rect2d(45, 16, 30, 32)), sensor);
  MatchParams p;
  p.num_disparities = 24;
  p.window = 7;
  p.subpixel = false;
  NccMatcher ncc;
  const DisparityMap m = matchOrDie(ncc, pair.left, pair.right, p);
  const Reference ref = bruteForce(pair.left, pair.right, p);
  int evaluated = 0, same_valid = 0, score_checked = 0;
  double worst_score_error = 0;
  for (int y = 0; y < m.disparity.rows; ++y) {
    for (int x = 0; x < m.disparity.cols; ++x) {
      const int j = ref.best.at<int>(y, x);
      // The matcher's validity rule, applied to the reference: a peak inside the range whose two
      // neighbours are candidates too (their right windows inside the image), and the cross-check.
      const int rad = p.window / 2, W = m.disparity.cols;
      const int xr = x - (p.min_disparity + j);
      bool valid = j > 0 && j < p.num_disparities - 1 && xr - 1 >= rad && xr + 1 < W - rad;
      if (valid) {
        const int jr = ref.right_best.at<int>(y, xr);
        valid = jr >= 0 && std::abs(jr - j) <= p.cross_check_tolerance_px;
      }
      ++evaluated;
      same_valid += valid == (m.valid.at<std::uint8_t>(y, x) != 0);
      if (j >= 0 && std::isfinite(m.score.at<float>(y, x))) {
        worst_score_error =
            std::max(worst_score_error, std::abs(m.score.at<float>(y, x) - ref.best_score.at<double>(y, x)));
        ++score_checked;
      }
      if (valid && m.valid.at<std::uint8_t>(y, x)) {
        EXPECT_EQ(m.disparity.at<float>(y, x), static_cast<float>(p.min_disparity + j)) << x << "," << y;
      }
    }
  }
  // Float running sums agree with double to ~1e-5 in NCC; only exact near-ties may pick another index.
  EXPECT_LT(worst_score_error, 1e-3);
  EXPECT_GT(score_checked, evaluated / 2);
  EXPECT_GT(same_valid, 0.995 * evaluated);
}

TEST(NccMatcher, DisparityRangeHandling) {
  NccMatcher ncc;
  // Negative disparities (a pair whose right view is shifted the other way).
  {
    const SyntheticPair pair = render(planeScene(-6.3, 0.0, 0.0), smallSensor());
    MatchParams p = params64();
    p.min_disparity = -16;
    p.num_disparities = 32;
    const auto s = stats(matchOrDie(ncc, pair.left, pair.right, p), pair, interiorMask(pair, p));
    EXPECT_GT(s.density, 0.99);
    EXPECT_LT(s.rms_inlier_px, 0.05);
  }
  // A true disparity outside the range: there is no true peak, and a smooth texture's NCC surface has
  // coherent false maxima that pass the cross-check (a 2-D local maximum of NCC(x, d) is the best along
  // both the left and the right line through it). Their score is low — the score layer shows it — and
  // min_score rejects them, while true matches (score ≈ 0.99) are unaffected.
  {
    const SyntheticPair pair = render(planeScene(3.0, 0.0, 0.0), smallSensor());
    MatchParams p = params64();
    p.min_disparity = 12;
    const DisparityMap m = matchOrDie(ncc, pair.left, pair.right, p);
    std::vector<float> scores;
    for (int y = 0; y < m.valid.rows; ++y) {
      for (int x = 0; x < m.valid.cols; ++x) {
        if (m.valid.at<std::uint8_t>(y, x)) scores.push_back(m.score.at<float>(y, x));
      }
    }
    ASSERT_FALSE(scores.empty());
    std::nth_element(scores.begin(), scores.begin() + scores.size() / 2, scores.end());
    EXPECT_LT(scores[scores.size() / 2], 0.7);
    p.min_score = 0.8;
    const DisparityMap strict = matchOrDie(ncc, pair.left, pair.right, p);
    EXPECT_LT(cv::countNonZero(strict.valid) / static_cast<double>(strict.valid.total()), 0.01);
    const SyntheticPair in_range = render(planeScene(20.0, 0.0, 0.0), smallSensor());
    EXPECT_GT(validFraction(matchOrDie(ncc, in_range.left, in_range.right, p), interiorMask(in_range, p)),
              0.99);
  }
  // A disparity just outside the range: the best candidate is the boundary itself, which is not a
  // confirmed peak and is rejected rather than reported as the boundary value.
  {
    const SyntheticPair pair = render(planeScene(7.4, 0.0, 0.0), smallSensor());
    MatchParams p = params64();
    p.min_disparity = 8;
    const DisparityMap m = matchOrDie(ncc, pair.left, pair.right, p);
    cv::Mat at_edge = m.valid & (m.disparity < 8.5f);
    EXPECT_EQ(cv::countNonZero(at_edge), 0);
  }
}

TEST(NccMatcher, DegenerateButValidInputsGiveWellFormedMaps) {
  // Smallest sizes, one disparity, ranges mostly outside the image, windows as large as the image: no crash,
  // maps of the input size, valid ⇔ finite disparity inside the range — with every compiled kernel.
  struct Case {
    int w, h, window, min_disparity, num_disparities;
  } cases[] = {{3, 3, 3, 0, 1},   {5, 40, 5, 0, 1},   {9, 9, 9, 0, 4},     {40, 5, 3, -30, 64},
               {64, 8, 7, 50, 3}, {64, 64, 3, -3, 7}, {17, 200, 15, 0, 2}, {300, 20, 3, 0, 297}};
  SyntheticSensor sensor;
  sensor.size = {300, 200};
  const SyntheticPair pair = render(planeScene(1.5, 0.0, 0.0), sensor);
  const auto check = [&](NccMatcher& ncc, const Case& c) {
    const cv::Rect roi(0, 0, c.w, c.h);
    MatchParams p;
    p.window = c.window;
    p.min_disparity = c.min_disparity;
    p.num_disparities = c.num_disparities;
    p.uniqueness_ratio = 0.1;
    auto m = ncc.match(pair.left(roi).clone(), pair.right(roi).clone(), p);
    ASSERT_TRUE(m.ok()) << c.w << "x" << c.h << " w" << c.window << ": " << m.status();
    ASSERT_EQ(m->disparity.size(), cv::Size(c.w, c.h));
    for (int y = 0; y < c.h; ++y) {
      for (int x = 0; x < c.w; ++x) {
        const float d = m->disparity.at<float>(y, x);
        ASSERT_EQ(m->valid.at<std::uint8_t>(y, x) != 0, std::isfinite(d));
        if (std::isfinite(d)) {
          ASSERT_GE(d, c.min_disparity);
          ASSERT_LE(d, c.min_disparity + c.num_disparities - 1);
        }
      }
    }
  };
  for (NccKernel k : {NccKernel::kGeneric, NccKernel::kAvx2, NccKernel::kAvx512}) {
    if (!nccKernelSupported(k)) continue;
    NccMatcher ncc(NccOptions{SubpixelFit::kGaussian, k});
    for (const Case& c : cases) check(ncc, c);
  }
}

TEST(NccMatcher, OutputLayersAreConsistent) {
  const SyntheticPair pair = render(stepScene(10.0, 30.0, cv::Rect2d(150, 60, 100, 120)), smallSensor());
  const MatchParams p = params64();
  NccMatcher ncc;
  const DisparityMap m = matchOrDie(ncc, pair.left, pair.right, p);
  ASSERT_EQ(m.disparity.type(), CV_32FC1);
  ASSERT_EQ(m.valid.type(), CV_8UC1);
  ASSERT_EQ(m.score.type(), CV_32FC1);
  const int r = p.window / 2;
  for (int y = 0; y < m.disparity.rows; ++y) {
    for (int x = 0; x < m.disparity.cols; ++x) {
      const float d = m.disparity.at<float>(y, x), sc = m.score.at<float>(y, x);
      const bool v = m.valid.at<std::uint8_t>(y, x) != 0;
      ASSERT_EQ(v, std::isfinite(d)) << x << "," << y;
      ASSERT_TRUE(m.valid.at<std::uint8_t>(y, x) == 0 || m.valid.at<std::uint8_t>(y, x) == 255);
      if (v) {
        ASSERT_GE(d, p.min_disparity);
        ASSERT_LE(d, p.min_disparity + p.num_disparities - 1);
        ASSERT_TRUE(std::isfinite(sc));
      }
      if (std::isfinite(sc)) {
        ASSERT_GE(sc, -1.001f);
        ASSERT_LE(sc, 1.001f);
      }
      if (x < r || x >= m.disparity.cols - r) {
        ASSERT_FALSE(std::isfinite(sc)) << "window outside the image";
      }
    }
  }
  // Correct matches of a textured scene correlate strongly.
  std::vector<float> scores;
  for (int y = 0; y < m.score.rows; ++y) {
    for (int x = 0; x < m.score.cols; ++x) {
      if (m.valid.at<std::uint8_t>(y, x)) scores.push_back(m.score.at<float>(y, x));
    }
  }
  ASSERT_FALSE(scores.empty());
  std::nth_element(scores.begin(), scores.begin() + scores.size() / 2, scores.end());
  EXPECT_GT(scores[scores.size() / 2], 0.9);
}

}  // namespace
}  // namespace mvhsi::stereo
