// SPDX-License-Identifier: Apache-2.0
// The rules that keep gross outliers out of what the reconstruction calls matched: the precision of a window
// match (recon/match_precision.h), the evidence a single-pair point needs (recon/single_pair.h) and the
// matches whose window reaches across a depth jump (recon/hole_fill.h), on small synthetic inputs with known
// answers; and how the cloud reports what it holds (surface quality, shares, target region).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "core/recon/hole_fill.h"
#include "core/recon/match_precision.h"
#include "core/recon/point_cloud.h"
#include "core/recon/single_pair.h"

namespace mvhsi::recon {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// A 64×64 match map: disparity 10 everywhere, NCC `score`.
stereo::DisparityMap uniformMatches(float score) {
  stereo::DisparityMap dm;
  dm.disparity = cv::Mat(64, 64, CV_32F, cv::Scalar(10));
  dm.valid = cv::Mat(64, 64, CV_8U, cv::Scalar(255));
  dm.score = cv::Mat(64, 64, CV_32F, cv::Scalar(score));
  return dm;
}

// σ_d = √(2σ_n²/Σg_x²) with σ_n² = var·(1 − NCC): for stripes across the epipolar line (a sine of period 32
// px, amplitude 40) the bound follows from the window's gradient; stripes along the line carry no g_x and
// locate nothing, however high the NCC; a weak match (NCC 0.2: little shared texture) of a window holding
// noise alone locates nothing either.
TEST(MatchPrecision, IsTheCramerRaoBoundAcrossTheEpipolarLine) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 2);
  cv::Mat across(64, 64, CV_32F), along(64, 64, CV_32F), flat(64, 64, CV_32F);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      across.at<float>(y, x) = static_cast<float>(100 + 40 * std::sin(2 * M_PI * x / 32));
      along.at<float>(y, x) = static_cast<float>(100 + 40 * std::sin(2 * M_PI * y / 32));
      flat.at<float>(y, x) = static_cast<float>(100 + noise(rng));
    }
  const stereo::DisparityMap dm = uniformMatches(0.99f);
  double m = 0, m2 = 0, gx2 = 0;  // the 11×11 window at (32, 32)
  for (int y = 27; y <= 37; ++y)
    for (int x = 27; x <= 37; ++x) {
      const double l = across.at<float>(y, x);
      m += l / 121, m2 += l * l / 121;
      gx2 += std::pow(0.5 * (across.at<float>(y, x + 1) - across.at<float>(y, x - 1)), 2) / 121;
    }
  const double sn2 = (m2 - m * m) * 0.01;
  const double expected = std::sqrt(2 * sn2 / (121 * (gx2 - sn2 / 2)));
  EXPECT_NEAR(disparitySigma(across, dm, 11).at<float>(32, 32), expected, 1e-3 * expected);
  EXPECT_GT(disparitySigma(along, dm, 11).at<float>(32, 32), 100 * expected) << "texture along the line";
  EXPECT_GT(disparitySigma(flat, uniformMatches(0.2f), 11).at<float>(32, 32), 0.25) << "noise alone";
  // No match, or a matcher without scores: no σ.
  stereo::DisparityMap none = uniformMatches(0.99f);
  none.disparity.at<float>(10, 10) = kNaN;
  none.score.at<float>(20, 20) = kNaN;
  const cv::Mat s_none = disparitySigma(across, none, 11);
  EXPECT_TRUE(std::isnan(s_none.at<float>(10, 10)));
  EXPECT_TRUE(std::isnan(s_none.at<float>(20, 20)));
}

// A lone edge at x = 40 on a slanted surface (disparity 10 + 0.2·x): the window of x = 36 holds the edge
// 4 px right of its centre and matches the edge's disparity, 0.2·4 = 0.8 px off its own; the windows on the
// edge and those without texture have no bias; texture spread over the window (noise everywhere) has its
// centroid near the centre and counts no bias either.
TEST(MatchPrecision, ALoneFeatureOffTheCentreBiasesTheMatchOnASlope) {
  cv::Mat edge(64, 80, CV_32F, cv::Scalar(50));
  edge(cv::Rect(40, 0, 40, 64)).setTo(150);
  stereo::DisparityMap dm;
  dm.disparity.create(64, 80, CV_32F);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 80; ++x) dm.disparity.at<float>(y, x) = static_cast<float>(10 + 0.2 * x);
  dm.score = cv::Mat(64, 80, CV_32F, cv::Scalar(0.99));
  const cv::Mat bias = disparityOffsetBias(edge, dm, 11);
  EXPECT_NEAR(bias.at<float>(32, 36), 0.2 * 3.5, 0.05) << "centroid between the edge's two gradient pixels";
  EXPECT_EQ(bias.at<float>(32, 40), 0.0f) << "on the edge: the texture is at the centre";
  EXPECT_EQ(bias.at<float>(32, 15), 0.0f) << "no texture in the window";
  std::mt19937 rng(3);
  std::normal_distribution<double> grain(100, 20);
  cv::Mat textured(64, 80, CV_32F);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 80; ++x) textured.at<float>(y, x) = static_cast<float>(grain(rng));
  const cv::Mat spread = disparityOffsetBias(textured, dm, 11);
  EXPECT_LT(cv::countNonZero(spread(cv::Rect(10, 10, 60, 44)) > 0.25), 0.05 * 60 * 44);
}

constexpr double kF = 3273;  // the rig's focal length, px
constexpr int kW = 200, kH = 160;

// A fronto-parallel plane at 170 mm matched by three pairs, as fuseDepths leaves it, with four pair depth
// maps equal to the plane.
struct Fused {
  PointCloud cloud;
  cv::Mat rays, single_pair;
  std::vector<cv::Mat> depth, score;
  std::vector<double> inv_fb;
};

Fused planeCloud() {
  Fused f;
  f.rays.create(kH, kW, CV_64FC2);
  f.cloud.xyz.create(kH, kW, CV_32FC3);
  f.cloud.pairs = cv::Mat(kH, kW, CV_8U, cv::Scalar(3));
  f.cloud.confidence = cv::Mat(kH, kW, CV_32F, cv::Scalar(0.9));
  f.cloud.spread_mm = cv::Mat(kH, kW, CV_32F, cv::Scalar(0.01));
  f.single_pair = cv::Mat::zeros(kH, kW, CV_8U);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const double x = (u - kW / 2.0) / kF, y = (v - kH / 2.0) / kF;
      f.rays.at<cv::Vec2d>(v, u) = {x, y};
      f.cloud.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(float(x * 170), float(y * 170), 170.f);
    }
  for (int k = 0; k < 4; ++k) {
    f.depth.push_back(cv::Mat(kH, kW, CV_32F, cv::Scalar(170)));
    f.score.push_back(cv::Mat(kH, kW, CV_32F, cv::Scalar(0.95)));
    f.inv_fb.push_back(1.0 / (kF * 70.0));
  }
  return f;
}

// Marks (u, v) as resting on pair k alone, at depth z.
void makeSinglePair(Fused* f, int u, int v, int k, float z) {
  const cv::Vec2d r = f->rays.at<cv::Vec2d>(v, u);
  f->cloud.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(float(r[0] * z), float(r[1] * z), z);
  f->cloud.pairs.at<uint8_t>(v, u) = 1;
  f->single_pair.at<uint8_t>(v, u) = static_cast<uint8_t>(k + 1);
  f->depth[static_cast<size_t>(k)].at<float>(v, u) = z;
}

FusionOptions rigFusion() {
  FusionOptions o;
  // The four virtual cameras of the rig around the centre camera (2d = 70 mm baselines).
  o.camera_centres = {cv::Vec3d(-70, 0, 0), cv::Vec3d(70, 0, 0), cv::Vec3d(0, -70, 0), cv::Vec3d(0, 70, 0)};
  return o;
}

// One disparity pixel is 170²/(3273·70) = 0.126 mm here: a single pair 0.05 mm off the multi-pair surface
// agrees with it, one 1 mm (8 px) off does not — it is a wrong match, however good its score.
TEST(SinglePair, TheSurroundingMultiPairSurfaceDecides) {
  Fused f = planeCloud();
  for (int v = 60; v < 100; ++v) {
    makeSinglePair(&f, 90, v, 0, 170.05f);
    makeSinglePair(&f, 110, v, 1, 171.0f);
  }
  const SinglePairStats st = confirmSinglePairPoints(&f.cloud, f.single_pair, f.depth, f.score, f.inv_fb,
                                                     f.rays, rigFusion(), kF, 11, SinglePairOptions{});
  EXPECT_EQ(st.candidates, 80);
  EXPECT_EQ(st.by_surface, 80);
  EXPECT_EQ(st.kept_surface, 40);
  EXPECT_EQ(st.removed, 40);
  for (int v = 60; v < 100; ++v) {
    EXPECT_EQ(f.cloud.pairs.at<uint8_t>(v, 90), 1);
    EXPECT_EQ(f.cloud.pairs.at<uint8_t>(v, 110), 0);
    EXPECT_TRUE(std::isnan(f.cloud.xyz.at<cv::Vec3f>(v, 110)[2]));
  }
}

// A region only one pair sees (another pair's view dark, say) beside multi-pair points: the surface grows
// from its multi-pair border through the single-pair points consistent with it, across the whole region —
// and a strip of wrong matches 1 mm off inside it is not confirmed, but rejected where the grown surface
// surrounds it.
TEST(SinglePair, TheSurfaceGrowsFromItsMultiPairBorder) {
  Fused f = planeCloud();
  for (int v = 0; v < kH; ++v)
    for (int u = 40; u < kW; ++u) makeSinglePair(&f, u, v, 1, 170.0f);
  for (int v = 70; v < 90; ++v)
    for (int u = 150; u < 154; ++u) makeSinglePair(&f, u, v, 1, 171.0f);
  const SinglePairStats st = confirmSinglePairPoints(&f.cloud, f.single_pair, f.depth, f.score, f.inv_fb,
                                                     f.rays, rigFusion(), kF, 11, SinglePairOptions{});
  EXPECT_EQ(st.candidates, kH * (kW - 40));
  EXPECT_EQ(st.kept_surface, kH * (kW - 40) - 80) << "160 px from the nearest multi-pair point";
  EXPECT_EQ(st.removed, 80);
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(80, kW - 1), 1);
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(80, 152), 0);
  SinglePairOptions one_pass;
  one_pass.max_passes = 1;
  Fused g = planeCloud();
  for (int v = 0; v < kH; ++v)
    for (int u = 40; u < kW; ++u) makeSinglePair(&g, u, v, 1, 170.0f);
  EXPECT_LT(confirmSinglePairPoints(&g.cloud, g.single_pair, g.depth, g.score, g.inv_fb, g.rays, rigFusion(),
                                    kF, 11, one_pass)
                .kept_surface,
            kH * 40)
      << "one pass reaches only half the support radius (≈ 19 px) past the multi-pair points";
}

// Far from any multi-pair point the visibility argument decides. On a fronto-parallel surface every camera
// sees it alike, so nothing explains why only one pair matched: removed. On a flank facing its camera (+x,
// the right mirror) and edge-on to the others, the pair is believed — if its own surface covers its whole
// window and its score is strong.
TEST(SinglePair, AwayFromTheMultiPairSurfaceVisibilityAndScoreDecide) {
  Fused frontal = planeCloud();
  frontal.cloud.pairs.setTo(0);
  for (int v = 60; v < 100; ++v)
    for (int u = 60; u < 140; ++u) makeSinglePair(&frontal, u, v, 1, 170.0f);
  SinglePairStats st =
      confirmSinglePairPoints(&frontal.cloud, frontal.single_pair, frontal.depth, frontal.score,
                              frontal.inv_fb, frontal.rays, rigFusion(), kF, 11, {});
  EXPECT_EQ(st.by_surface, 0);
  EXPECT_EQ(st.kept_visible, 0);
  EXPECT_EQ(st.removed, 40 * 80);

  // A flank at 80° to the line of sight, its normal towards +x: z = 170 + 0.3 mm per pixel along u.
  Fused flank = planeCloud();
  flank.cloud.pairs.setTo(0);
  for (auto& d : flank.depth)
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) d.at<float>(v, u) = static_cast<float>(170 + 0.3 * (u - kW / 2));
  for (int v = 60; v < 100; ++v)
    for (int u = 60; u < 130; ++u) makeSinglePair(&flank, u, v, 1, flank.depth[1].at<float>(v, u));
  flank.score[1].at<float>(80, 100) = 0.6f;  // a weak match
  // A patchy flank: (110, 80) has no left neighbours within 2 px; its surface is known from the right ones.
  flank.depth[1].at<float>(80, 108) = flank.depth[1].at<float>(80, 109) = kNaN;
  // The pair's surface ends at u = 130 (a silhouette): the 11-px window of u = 128 has one column of it in
  // its right half (11 of 55 pixels, less than a quarter), that of u = 126 three.
  for (int v = 0; v < kH; ++v)
    for (int u = 130; u < kW; ++u) flank.depth[1].at<float>(v, u) = kNaN;
  st = confirmSinglePairPoints(&flank.cloud, flank.single_pair, flank.depth, flank.score, flank.inv_fb,
                               flank.rays, rigFusion(), kF, 11, {});
  EXPECT_EQ(flank.cloud.pairs.at<uint8_t>(80, 90), 1) << "seen face-on by its camera, edge-on by the others";
  EXPECT_EQ(flank.cloud.pairs.at<uint8_t>(80, 100), 0) << "score below min_score";
  EXPECT_EQ(flank.cloud.pairs.at<uint8_t>(80, 110), 1) << "its normal from one side";
  EXPECT_EQ(flank.cloud.pairs.at<uint8_t>(80, 128), 0) << "its window reaches past the surface's end";
  EXPECT_EQ(flank.cloud.pairs.at<uint8_t>(80, 126), 1);
  EXPECT_GT(st.kept_visible, 0);
  // Seen from behind by its camera (the left mirror): removed.
  Fused back = flank;
  back.single_pair.setTo(0);
  for (int v = 60; v < 100; ++v)
    for (int u = 60; u < 120; ++u) makeSinglePair(&back, u, v, 0, back.depth[1].at<float>(v, u));
  back.depth[0] = back.depth[1].clone();
  st = confirmSinglePairPoints(&back.cloud, back.single_pair, back.depth, back.score, back.inv_fb, back.rays,
                               rigFusion(), kF, 11, {});
  EXPECT_EQ(st.kept_visible, 0);
}

// Points of a thin strip (an edge's matches, a silhouette's) determine the surface along the strip only:
// they confirm nothing beside it.
TEST(SinglePair, AStripOfMultiPairPointsDecidesNothingBesideIt) {
  Fused f = planeCloud();
  f.cloud.pairs.setTo(0);
  f.cloud.pairs(cv::Rect(98, 0, 2, kH)).setTo(3);
  for (int v = 0; v < kH; ++v)
    for (int u = 100; u < 110; ++u) makeSinglePair(&f, u, v, 1, 170.0f);
  const SinglePairStats st = confirmSinglePairPoints(&f.cloud, f.single_pair, f.depth, f.score, f.inv_fb,
                                                     f.rays, rigFusion(), kF, 11, SinglePairOptions{});
  EXPECT_EQ(st.by_surface, 0);
}

// Any matched point off the smooth surface of its neighbours goes, however many pairs agreed on it: a 4×4
// patch 0.3 mm (2.4 disparity pixels) behind a plane; nothing of a tilted plane.
TEST(OffSurface, MatchedPointsOffTheirNeighboursSurfaceAreRemoved) {
  Fused f = planeCloud();
  for (int v = 80; v < 84; ++v)
    for (int u = 100; u < 104; ++u) {
      const cv::Vec2d r = f.rays.at<cv::Vec2d>(v, u);
      f.cloud.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(float(r[0] * 170.3), float(r[1] * 170.3), 170.3f);
    }
  EXPECT_EQ(removeOffSurfaceMatches(&f.cloud, f.inv_fb, rigFusion(), kF, SinglePairOptions{}), 16);
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(81, 101), 0);
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(81, 105), 3);
  Fused tilted = planeCloud();
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const double z = 170 + 0.02 * (u - kW / 2) + 0.01 * (v - kH / 2);
      const cv::Vec2d r = tilted.rays.at<cv::Vec2d>(v, u);
      tilted.cloud.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(float(r[0] * z), float(r[1] * z), float(z));
    }
  EXPECT_EQ(removeOffSurfaceMatches(&tilted.cloud, tilted.inv_fb, rigFusion(), kF, SinglePairOptions{}), 0);
}

TEST(SinglePair, DisabledKeepsEverything) {
  Fused f = planeCloud();
  makeSinglePair(&f, 100, 80, 0, 175.0f);
  SinglePairOptions off;
  off.enabled = false;
  const SinglePairStats st = confirmSinglePairPoints(&f.cloud, f.single_pair, f.depth, f.score, f.inv_fb,
                                                     f.rays, rigFusion(), kF, 11, off);
  EXPECT_EQ(st.removed, 0);
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(80, 100), 1);
}

// Two planes 3 mm apart meet at u = 100 (a silhouette over a background): every match whose 11-px window
// (radius 6) reaches across the step goes; a flank that changes by 5 footprints per pixel (79°) is a surface,
// not a jump.
TEST(DepthJumps, MatchesWhoseWindowCrossesAJumpAreRemoved) {
  Fused f = planeCloud();
  for (int v = 0; v < kH; ++v)
    for (int u = 100; u < kW; ++u) {
      const cv::Vec2d r = f.rays.at<cv::Vec2d>(v, u);
      f.cloud.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(float(r[0] * 173), float(r[1] * 173), 173.f);
    }
  const int n = removeMatchesAtDepthJumps(&f.cloud, 6, 10, kF);
  EXPECT_EQ(n, 14 * kH);  // u = 93 … 106
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(80, 93), 0);
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(80, 106), 0);
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(80, 92), 3);
  EXPECT_EQ(f.cloud.pairs.at<uint8_t>(80, 107), 3);

  Fused slope = planeCloud();
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const double z = 170 + 5 * (u - kW / 2) * 170 / kF;
      const cv::Vec2d r = slope.rays.at<cv::Vec2d>(v, u);
      slope.cloud.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(float(r[0] * z), float(r[1] * z), float(z));
    }
  EXPECT_EQ(removeMatchesAtDepthJumps(&slope.cloud, 6, 10, kF), 0);
}

// How each point was obtained, as one number, and the shares over a region.
TEST(PointCloudProvenance, QualitySharesAndTargetRegion) {
  PointCloud c;
  c.pairs = cv::Mat::zeros(40, 40, CV_8U);
  c.filled = cv::Mat::zeros(40, 40, CV_8U);
  c.xyz = cv::Mat(40, 40, CV_32FC3, cv::Scalar(0, 0, 170));
  c.pairs(cv::Rect(10, 10, 20, 20)).setTo(3);
  c.pairs(cv::Rect(10, 10, 20, 5)).setTo(1);
  c.filled(cv::Rect(15, 20, 5, 5)).setTo(255);
  c.pairs(cv::Rect(15, 20, 5, 5)).setTo(0);
  c.pairs(cv::Rect(22, 20, 2, 2)).setTo(0);  // a hole of the target, not filled
  c.pairs(cv::Rect(35, 35, 2, 2)).setTo(2);  // a speck elsewhere
  const cv::Mat q = c.surfaceQuality();
  EXPECT_EQ(q.at<uint8_t>(0, 0), kNoPoint);
  EXPECT_EQ(q.at<uint8_t>(22, 17), kFilled);
  EXPECT_EQ(q.at<uint8_t>(12, 12), kOnePair);
  EXPECT_EQ(q.at<uint8_t>(27, 27), kTwoPairs + 1);  // three pairs
  const cv::Mat view(40, 40, CV_8U, cv::Scalar(255));
  const cv::Mat target = targetRegion(c, view);
  EXPECT_EQ(cv::countNonZero(target), 400) << "the 20×20 surface with its hole, not the speck";
  const PointShares s = pointShares(c, target);
  EXPECT_EQ(s.pixels, 400);
  EXPECT_NEAR(s.matched, (400 - 25 - 4) / 400.0, 1e-12);
  EXPECT_NEAR(s.single_pair, 100 / 400.0, 1e-12);
  EXPECT_NEAR(s.filled, 25 / 400.0, 1e-12);
  const PointShares all = pointShares(c, view);
  EXPECT_EQ(all.pixels, 1600);
  EXPECT_NEAR(all.matched, (371 + 4) / 1600.0, 1e-12);
}

}  // namespace
}  // namespace mvhsi::recon
