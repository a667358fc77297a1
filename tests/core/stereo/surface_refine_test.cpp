// SPDX-License-Identifier: Apache-2.0
// Slanted-window refinement (surface-guided re-matching, core/stereo/surface_refine.h): on steep slanted
// planes, where fronto-parallel windows are biased and lose matches, the warped passes recover the true
// disparity; on fronto-parallel planes and at depth steps they change nothing for the worse.
#include "core/stereo/surface_refine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/stereo/ncc_matcher.h"
#include "tests/core/stereo/stereo_test_util.h"

namespace mvhsi::stereo {
namespace {

using testing::interiorMask;
using testing::matchOrDie;
using testing::render;
using testing::stats;

using testing::smallSensor;

DisparityMap refineOrDie(StereoMatcher& m, const SyntheticPair& pair, const MatchParams& p,
                         const DisparityMap& first, const SurfaceRefineOptions& o = {},
                         SurfaceRefineStats* st = nullptr) {
  auto r = refineOnPredictedSurface(m, pair.left, pair.right, p, first, o, st);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *std::move(r) : DisparityMap{};
}

// Error of every pixel of `mask` where both maps are within 1 px of the truth (same pixels for both).
struct Common {
  double rms_a = 0, rms_b = 0, mean_a = 0, mean_b = 0;
  int n = 0;
};
Common onCommonPixels(const DisparityMap& a, const DisparityMap& b, const SyntheticPair& pair,
                      const cv::Mat& mask) {
  Common c;
  double sa = 0, sb = 0, sa2 = 0, sb2 = 0;
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const float da = a.disparity.at<float>(y, x), db = b.disparity.at<float>(y, x),
                  t = pair.disparity.at<float>(y, x);
      if (!(std::abs(da - t) <= 1) || !(std::abs(db - t) <= 1)) continue;  // inliers of both
      sa += da - t, sb += db - t, sa2 += (da - t) * (da - t), sb2 += (db - t) * (db - t);
      ++c.n;
    }
  if (c.n)
    c.rms_a = std::sqrt(sa2 / c.n), c.rms_b = std::sqrt(sb2 / c.n), c.mean_a = sa / c.n, c.mean_b = sb / c.n;
  return c;
}

// One scene matched by the fronto-parallel NCC pass, then refined (15×15 windows, the small sensor), with the
// error statistics of both over the same interior mask.
struct BeforeAfter {
  SyntheticPair pair;
  cv::Mat mask;
  DisparityMap first, refined;
  DisparityErrorStats s1, s2;
  SurfaceRefineStats refine;
};
BeforeAfter matchAndRefine(const std::vector<SyntheticSurface>& scene, int num_disparities,
                           double min_score = -1) {
  BeforeAfter r;
  r.pair = render(scene, smallSensor());
  NccMatcher ncc;
  MatchParams p;
  p.num_disparities = num_disparities;
  p.window = 15;
  if (min_score >= 0) p.min_score = min_score;
  r.mask = interiorMask(r.pair, p);
  r.first = matchOrDie(ncc, r.pair.left, r.pair.right, p);
  r.refined = refineOrDie(ncc, r.pair, p, r.first, {}, &r.refine);
  r.s1 = stats(r.first, r.pair, r.mask);
  r.s2 = stats(r.refined, r.pair, r.mask);
  return r;
}

TEST(SurfacePrediction, PlaneFitFillsAndExtrapolatesAPlaneExactly) {
  cv::Mat d(200, 300, CV_32F);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) d.at<float>(y, x) = static_cast<float>(20 + 0.35 * x - 0.2 * y);
  cv::Mat holed = d.clone();
  holed(cv::Rect(100, 60, 40, 52)).setTo(std::numeric_limits<float>::quiet_NaN());  // a hole
  holed(cv::Rect(260, 0, 40, 200)).setTo(std::numeric_limits<float>::quiet_NaN());  // an unmatched band
  SurfaceRefineOptions o;
  const cv::Mat p = predictDisparitySurface(holed, o);
  double worst_hole = 0, worst_band = 0;
  int band_predicted = 0;
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      const float e = std::abs(p.at<float>(y, x) - d.at<float>(y, x));
      if (x >= 100 && x < 140 && y >= 60 && y < 112) {
        ASSERT_TRUE(std::isfinite(e)) << x << "," << y;
        worst_hole = std::max(worst_hole, double(e));
      } else if (x >= 260 && x < 280 && y >= 20 && y < 180) {
        // Within ~1.5σ of the data's edge the plane is extrapolated.
        if (std::isfinite(e)) worst_band = std::max(worst_band, double(e)), ++band_predicted;
      }
    }
  EXPECT_LT(worst_hole, 0.01);
  EXPECT_LT(worst_band, 0.1);  // a predictor: the warped pass searches ±8 px around it
  EXPECT_GE(band_predicted, 20 * 160 * 95 / 100);
  // Far from any data: no prediction.
  EXPECT_FALSE(std::isfinite(p.at<float>(100, 299)));
}

// A textured plane whose disparity changes by 0.3 px per pixel along x (a surface sloped by ≈ 36° seen with
// the rig's 70 mm baseline at 170 mm) and 0.1 px/px along y: a 15×15 fronto-parallel window sees
// the right texture compressed by 30 %, biasing and losing matches; resampled along the predicted plane,
// the windows correspond again.
TEST(SurfaceRefine, SteepSlantedPlaneIsRecoveredWithinATenthOfAPixel) {
  const BeforeAfter r = matchAndRefine(planeScene(4.0, 0.3, 0.1), 128, 0.5);
  const auto& s1 = r.s1;
  const auto& s2 = r.s2;
  const SurfaceRefineStats& st = r.refine;
  const Common c = onCommonPixels(r.first, r.refined, r.pair, r.mask);
  std::printf(
      "steep plane: fronto-parallel density %.3f rms %.3f px bias %+.3f bad1 %.4f; refined density %.3f rms "
      "%.3f px "
      "bias %+.3f bad1 %.4f (passes %d, added %d, replaced %d); common %d px: %.3f → %.3f px\n",
      s1.density, s1.rms_inlier_px, s1.mean_error_px, s1.bad_1px, s2.density, s2.rms_inlier_px,
      s2.mean_error_px, s2.bad_1px, st.passes, st.added, st.replaced, c.n, c.rms_a, c.rms_b);
  EXPECT_GT(s2.density, 0.97);
  EXPECT_GT(s2.density, s1.density);
  EXPECT_LT(s2.rms_inlier_px, 0.1);
  EXPECT_LT(std::abs(s2.mean_error_px), 0.02);
  EXPECT_LT(s2.bad_1px, 0.005);  // fronto-parallel: 0.10
  EXPECT_LT(c.rms_b, 0.5 * c.rms_a)
      << "the warped windows must remove the fronto-parallel windows' slope error";
}

// Fronto-parallel and gently slanted planes: the refinement must not make them worse.
TEST(SurfaceRefine, GentlePlaneIsNotDegraded) {
  const BeforeAfter r = matchAndRefine(planeScene(20.0, 0.013, 0.007), 64);
  const auto& s1 = r.s1;
  const auto& s2 = r.s2;
  std::printf("gentle plane: rms %.4f → %.4f px, bias %+.4f → %+.4f, density %.4f → %.4f\n", s1.rms_inlier_px,
              s2.rms_inlier_px, s1.mean_error_px, s2.mean_error_px, s1.density, s2.density);
  EXPECT_LT(s2.rms_inlier_px, s1.rms_inlier_px + 0.005);
  EXPECT_LT(std::abs(s2.mean_error_px), 0.01);
  EXPECT_GE(s2.density, s1.density);
}

// A curved surface (the fronto-parallel matcher's worst case in docs/stereo.md: 0.11 px from slope and
// curvature): the warp follows the prediction's curvature too, so the window-model error shrinks.
TEST(SurfaceRefine, CurvedSurfaceErrorShrinks) {
  const BeforeAfter r = matchAndRefine(sinusoidScene(30.0, 4.0, 160.0), 64);
  const auto& s1 = r.s1;
  const auto& s2 = r.s2;
  std::printf("curved: rms %.4f → %.4f px, bad1 %.4f → %.4f, density %.4f → %.4f\n", s1.rms_inlier_px,
              s2.rms_inlier_px, s1.bad_1px, s2.bad_1px, s1.density, s2.density);
  EXPECT_LT(s2.rms_inlier_px, 0.6 * s1.rms_inlier_px);  // measured 0.112 → 0.042 px
  EXPECT_LE(s2.bad_1px, s1.bad_1px + 0.001);
  EXPECT_GE(s2.density, s1.density - 0.001);
}

// At a depth step the prediction blends the two surfaces; the warped pass must not turn that into wrong
// matches (they fail its checks or disagree with the first estimate, which is then kept).
TEST(SurfaceRefine, DepthStepGetsNoNewGrossErrors) {
  const BeforeAfter r = matchAndRefine(stepScene(10.0, 30.0, cv::Rect2d(110, 60, 120, 120)), 64);
  const auto& s1 = r.s1;
  const auto& s2 = r.s2;
  std::printf("step: bad1 %.4f → %.4f, rms %.4f → %.4f, density %.4f → %.4f\n", s1.bad_1px, s2.bad_1px,
              s1.rms_inlier_px, s2.rms_inlier_px, s1.density, s2.density);
  EXPECT_LT(s2.bad_1px, s1.bad_1px + 0.002);
  EXPECT_LT(s2.rms_inlier_px, s1.rms_inlier_px + 0.005);
}

// Where the predicted surface minifies the right image (the right camera sees it more frontally: here 3
// right pixels per left pixel), point-sampling the warp aliases texture finer than the left pixel, which the
// left camera's pixel integrated away: the warp is low-passed there; elsewhere it is left untouched.
// The row warp is cv::remap's Lanczos-4 along rows: the same values to the bit (including the taps at the
// row's ends), whole-pixel shifts copy pixels, and samples without a prediction or outside the row are 0.
TEST(SurfaceRefine, RowWarpIsRemapsLanczosAlongTheRows) {
  constexpr int W = 400, H = 6;
  cv::Mat right(H, W, CV_32F), pred(H, W, CV_32F), shift(H, W, CV_32F, cv::Scalar(-7.0f));
  cv::Mat mapx(H, W, CV_32F), mapy(H, W, CV_32F);
  constexpr double kPeriod = 9.0, kAmplitude = 50.0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      right.at<float>(y, x) = static_cast<float>(100 + kAmplitude * std::sin(2 * CV_PI * x / kPeriod + y));
      pred.at<float>(y, x) = static_cast<float>(12.3 + 0.37 * x - 0.0011 * x * x + 0.7 * y);
      mapx.at<float>(y, x) = static_cast<float>(x - pred.at<float>(y, x));
      mapy.at<float>(y, x) = static_cast<float>(y);
    }
  pred.at<float>(2, 200) = std::numeric_limits<float>::quiet_NaN();
  mapx.at<float>(2, 200) = -1e6f;
  cv::Mat ours, theirs;
  warpAlongRows(right, pred, &ours);
  cv::remap(right, theirs, mapx, mapy, cv::INTER_LANCZOS4, cv::BORDER_CONSTANT, 0);
  double worst = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      worst = std::max(worst, std::abs(double(ours.at<float>(y, x)) - theirs.at<float>(y, x)));
  EXPECT_EQ(worst, 0.0) << "grey levels of 150";  // the same weights, products and order of summation
  EXPECT_EQ(ours.at<float>(2, 200), 0.0f);
  EXPECT_EQ(ours.at<float>(0, 0), 0.0f) << "source x = −12.3, outside the row";
  cv::Mat shifted;
  warpAlongRows(right, shift, &shifted);
  for (int x = 0; x + 7 < W; ++x) ASSERT_EQ(shifted.at<float>(3, x), right.at<float>(3, x + 7)) << x;
  EXPECT_EQ(shifted.at<float>(3, W - 1), 0.0f);
}

TEST(SurfaceRefine, MinifyingWarpIsLowPassedAndTheRestUntouched) {
  constexpr int W = 600, H = 4;
  const auto texture = [](double period) {
    cv::Mat r(H, W, CV_32F);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        r.at<float>(y, x) = static_cast<float>(100 + 50 * std::sin(2 * CV_PI * x / period));
    return r;
  };
  cv::Mat minify(H, W, CV_32F), same(H, W, CV_32F);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      minify.at<float>(y, x) = static_cast<float>(-2.0 * x + 20);  // x − p(x) = 3x − 20
      same.at<float>(y, x) = 5.0f;
    }
  const auto warp = [&](const cv::Mat& right, const cv::Mat& pred, bool antialias) {
    cv::Mat w;
    warpAlongRows(right, pred, &w);
    if (antialias) antialiasMinifiedWarp(right, pred, &w);
    return w;
  };
  const auto contrast = [](const cv::Mat& w) {
    cv::Scalar mean, sd;
    cv::meanStdDev(w(cv::Rect(20, 1, 150, 2)), mean, sd);  // x − p(x) stays inside the right image
    return sd[0];
  };
  // Period 2.5 right px: invisible to a left pixel 3 right pixels wide (a box of 3 passes 6 % of it), but
  // point-sampled every 3 px it aliases to full contrast.
  const cv::Mat fine = texture(2.5);
  const double aliased = contrast(warp(fine, minify, false)), filtered = contrast(warp(fine, minify, true));
  std::printf("period 2.5 px minified 3×: contrast point-sampled %.1f, low-passed %.1f (box of 3: %.1f)\n",
              aliased, filtered,
              50 / std::sqrt(2.0) * std::abs(std::sin(CV_PI * 3 / 2.5) / (3 * std::sin(CV_PI / 2.5))));
  EXPECT_GT(aliased, 30.0);
  EXPECT_LT(filtered, 0.25 * aliased);
  // Texture the left pixel resolves (period 30 right px = 10 left px) keeps its contrast.
  const cv::Mat coarse = texture(30);
  EXPECT_NEAR(contrast(warp(coarse, minify, true)), contrast(warp(coarse, minify, false)), 0.1 * 35.4);
  // No minification: bit-identical to the plain warp.
  const cv::Mat a = warp(fine, same, true), b = warp(fine, same, false);
  EXPECT_EQ(cv::countNonZero(a != b), 0);
}

TEST(SurfaceRefine, ZeroPassesReturnsTheInput) {
  const SyntheticPair pair = render(planeScene(20.0, 0.0, 0.0), smallSensor());
  NccMatcher ncc;
  MatchParams p;
  p.num_disparities = 64;
  const DisparityMap first = matchOrDie(ncc, pair.left, pair.right, p);
  SurfaceRefineOptions o;
  o.passes = 0;
  const DisparityMap same = refineOrDie(ncc, pair, p, first, o);
  EXPECT_EQ(cv::countNonZero(same.valid != first.valid), 0);
  cv::Mat a = first.disparity.clone(), b = same.disparity.clone();
  cv::patchNaNs(a, -1), cv::patchNaNs(b, -1);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace mvhsi::stereo
