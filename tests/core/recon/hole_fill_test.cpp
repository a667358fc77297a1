// SPDX-License-Identifier: Apache-2.0
// Hole filling and speckle removal on synthetic organised clouds with exact surfaces.
#include "core/recon/hole_fill.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include "core/recon/local_surface.h"

namespace mvhsi::recon {
namespace {

constexpr double kF = 3273;  // the rig's focal length, px
constexpr int kW = 400, kH = 300;

// A cloud whose every pixel lies on the surface z(x_n, y_n) (normalised ray coordinates), matched by 4 pairs.
struct Synthetic {
  PointCloud cloud;
  cv::Mat rays;
  cv::Mat mask;
};

Synthetic make(const std::function<double(double, double)>& z_of) {
  Synthetic s;
  s.rays.create(kH, kW, CV_64FC2);
  s.cloud.xyz.create(kH, kW, CV_32FC3);
  s.cloud.pairs = cv::Mat(kH, kW, CV_8U, cv::Scalar(4));
  s.cloud.confidence = cv::Mat(kH, kW, CV_32F, cv::Scalar(1));
  s.cloud.spread_mm = cv::Mat(kH, kW, CV_32F, cv::Scalar(0));
  s.mask = cv::Mat(kH, kW, CV_8U, cv::Scalar(255));
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const double x = (u - kW / 2.0) / kF, y = (v - kH / 2.0) / kF, z = z_of(x, y);
      s.rays.at<cv::Vec2d>(v, u) = {x, y};
      s.cloud.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(float(x * z), float(y * z), float(z));
    }
  return s;
}

// The surface as made, to compare with: its own buffers (a PointCloud copy shares the cloud's pixels, so
// filling or perturbing the cloud would change the "truth" too).
cv::Mat truthOf(const Synthetic& s) { return s.cloud.xyz.clone(); }

void punch(PointCloud* c, const cv::Rect& r) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c->xyz(r).setTo(cv::Scalar(nan, nan, nan));
  c->pairs(r).setTo(0);
}

// Tilted plane n·X = d: exactly 1/z linear in the ray coordinates.
double plane(double x, double y) {
  const cv::Vec3d n = cv::normalize(cv::Vec3d(0.14, -0.09, 1.0));
  return 170.0 / n.dot(cv::Vec3d(x, y, 1));
}

TEST(HoleFillTest, FillsAHoleInAPlaneExactly) {
  Synthetic s = make(plane);
  const cv::Mat truth = truthOf(s);
  const cv::Rect hole(150, 100, 70, 70);  // a 3.6 mm black square at 170 mm (max_radius_mm 4 = 77 px)
  punch(&s.cloud, hole);
  const HoleFillStats st = fillHoles(&s.cloud, s.rays, s.mask, kF, {});
  EXPECT_EQ(st.filled, hole.area());
  double max_err = 0;
  for (int v = hole.y; v < hole.br().y; ++v)
    for (int u = hole.x; u < hole.br().x; ++u) {
      ASSERT_TRUE(s.cloud.valid(u, v));
      EXPECT_EQ(s.cloud.filled.at<uint8_t>(v, u), 255);
      EXPECT_EQ(s.cloud.confidence.at<float>(v, u), 0.f);
      max_err =
          std::max(max_err, double(cv::norm(s.cloud.xyz.at<cv::Vec3f>(v, u) - truth.at<cv::Vec3f>(v, u))));
    }
  // A quadratic in 1/z represents the plane exactly: float rounding only (1e-5 relative of 170 mm).
  EXPECT_LT(max_err, 5e-3);
  EXPECT_EQ(s.cloud.validCount(), kW * kH);
}

TEST(HoleFillTest, FillsACylinderWithinItsQuarticTerm) {
  // Cylinder of radius 28.85 mm, axis along y, apex at 170 mm: z along the ray from the circle equation.
  Synthetic s = make([](double x, double) {
    const double R = 28.85, zc = 170 + R;  // centre at (0, zc); ray (x, 1)·t hits x²t² + (t − zc)² = R²
    const double a = x * x + 1, b = -2 * zc, c = zc * zc - R * R;
    return (-b - std::sqrt(b * b - 4 * a * c)) / (2 * a);
  });
  const cv::Mat truth = truthOf(s);
  const cv::Rect hole(260, 120, 70, 70);  // off the apex: slope ≈ 7°
  punch(&s.cloud, hole);
  fillHoles(&s.cloud, s.rays, s.mask, kF, {});
  double max_err = 0;
  for (int v = hole.y; v < hole.br().y; ++v)
    for (int u = hole.x; u < hole.br().x; ++u) {
      ASSERT_TRUE(s.cloud.valid(u, v));
      max_err = std::max(max_err,
                         double(std::abs(s.cloud.xyz.at<cv::Vec3f>(v, u)[2] - truth.at<cv::Vec3f>(v, u)[2])));
    }
  // A quadratic fit leaves the circle's quartic term: x⁴/(8R³) ≈ 1.3–2e-3 mm over the fit's ±4–4.4 mm support
  // (2.3e-3 mm measured at the hole's far corner); docs/reconstruction.md §3 states < 0.005 mm.
  EXPECT_LT(max_err, 5e-3);
  EXPECT_GT(max_err, 1e-5);  // a fill that copied the truth would not be a fit
}

TEST(HoleFillTest, DoesNotFillAcrossADepthStepOrOutsideTheSurface) {
  // Two planes 5 mm apart meeting at u = 200: the hole straddles the step.
  Synthetic s = make([](double x, double y) { return x < 0 ? plane(x, y) : plane(x, y) + 5; });
  punch(&s.cloud, cv::Rect(180, 100, 40, 40));
  // An open region: everything right of u = 330 is unmatched (background): not enclosed.
  punch(&s.cloud, cv::Rect(330, 0, kW - 330, kH));
  const HoleFillStats st = fillHoles(&s.cloud, s.rays, s.mask, kF, {});
  for (int v = 100; v < 140; ++v)
    for (int u = 180; u < 220; ++u) EXPECT_FALSE(s.cloud.valid(u, v)) << u << "," << v;
  for (int v = 0; v < kH; ++v)
    for (int u = 340; u < kW; ++u) ASSERT_FALSE(s.cloud.valid(u, v)) << u << "," << v;
  EXPECT_GT(st.candidates, 0);
}

TEST(HoleFillTest, ZeroRadiusTurnsItOff) {
  Synthetic s = make(plane);
  punch(&s.cloud, cv::Rect(150, 100, 20, 20));
  HoleFillOptions o;
  o.max_radius_mm = 0;
  EXPECT_EQ(fillHoles(&s.cloud, s.rays, s.mask, kF, o).filled, 0);
  EXPECT_TRUE(s.cloud.filled.empty());
}

TEST(HoleFillTest, SpecklesAreRemovedAndTheSurfaceKept) {
  Synthetic s = make(plane);
  // A textureless square (no matches) with a small island of false matches 3 mm off inside it.
  punch(&s.cloud, cv::Rect(150, 100, 77, 77));
  for (int v = 130; v < 140; ++v)
    for (int u = 180; u < 190; ++u) {
      s.cloud.pairs.at<uint8_t>(v, u) = 1;
      s.cloud.xyz.at<cv::Vec3f>(v, u) = cv::Vec3f(0, 0, 173);
    }
  const int before = s.cloud.validCount();
  EXPECT_EQ(removeSpeckles(&s.cloud, 185, 0.26), 100);
  EXPECT_EQ(s.cloud.validCount(), before - 100);
  EXPECT_FALSE(s.cloud.valid(185, 135));
  EXPECT_TRUE(s.cloud.valid(10, 10));
}

// A plane at 75° to the line of sight along x: 1/z = (n·r)/d with n = (sin 75°, 0, cos 75°).
double steepPlane(double x, double y) {
  const double a = 75 * CV_PI / 180;
  return 170.0 * std::cos(a) / cv::Vec3d(std::sin(a), 0, std::cos(a)).dot(cv::Vec3d(x, y, 1));
}

TEST(HoleFillTest, AFitOnAFlankIsJudgedAlongTheNormal) {
  // Depth noise of 0.05 mm RMS along the rays of a 75° flank is 0.05·cos 75° = 0.013 mm off the surface: the
  // fit reports both, and a hole there is filled with max_rms_mm 0.03 only when judged along the normal.
  Synthetic s = make(steepPlane);
  cv::RNG rng(7);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      cv::Vec3f& p = s.cloud.xyz.at<cv::Vec3f>(v, u);
      p *= static_cast<float>(1 + rng.gaussian(0.05) / p[2]);
    }
  const auto fit = fitLocalSurface(s.cloud, s.cloud.pairs > 0, cv::Rect(180, 130, 16, 16), 40, kF);
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->rms_mm, 0.05, 0.005);
  EXPECT_NEAR(fit->rms_normal_mm, 0.05 * std::cos(75 * CV_PI / 180), 0.002);
  punch(&s.cloud, cv::Rect(180, 130, 16, 16));
  HoleFillOptions o;
  o.max_rms_mm = 0.03;
  o.normal_rms = false;
  Synthetic depth_judged = s;
  depth_judged.cloud.xyz = s.cloud.xyz.clone();
  depth_judged.cloud.pairs = s.cloud.pairs.clone();
  EXPECT_EQ(fillHoles(&depth_judged.cloud, s.rays, s.mask, kF, o).filled, 0);
  o.normal_rms = true;
  EXPECT_EQ(fillHoles(&s.cloud, s.rays, s.mask, kF, o).filled, 16 * 16);
}

TEST(HoleFillTest, AFitSamplesItsWindowWithAStrideOfSideOverSampleSide) {
  // The cost of a fit follows its samples: a 96-px window (16-px tile, radius 40) is fitted from every pixel
  // by default (⌊96/56⌋ = 1), every second with sample_side 48 (the off-surface check's), and a 176-px one
  // (radius 80) every third.
  const Synthetic s = make(plane);
  const cv::Mat all = s.cloud.pairs > 0;
  ASSERT_EQ(cv::countNonZero(all(cv::Rect(100, 50, 176, 176))), 176 * 176);
  const auto dense = fitLocalSurface(s.cloud, all, cv::Rect(180, 130, 16, 16), 40, kF);
  const auto sparse = fitLocalSurface(s.cloud, all, cv::Rect(180, 130, 16, 16), 40, kF, 48);
  const auto wide = fitLocalSurface(s.cloud, all, cv::Rect(180, 130, 16, 16), 80, kF);
  ASSERT_TRUE(dense && sparse && wide);
  EXPECT_EQ(dense->samples, 96 * 96);
  EXPECT_EQ(sparse->samples, 48 * 48);
  EXPECT_EQ(wide->samples, 59 * 59);
  EXPECT_NEAR(sparse->depthAt(188, 138), dense->depthAt(188, 138), 1e-6);  // the same plane
}

TEST(HoleFillTest, TheLocalFitTrimsGrossOutliersAndKeepsTheNoise) {
  // A tilted plane with 0.02 mm Gaussian depth noise and every 50th point 1 mm off (50σ). Trimming at 3
  // robust σ (3 × 1.4826 × the median |residual| = 3σ for Gaussian noise) removes every outlier and keeps
  // 99.7 % of the rest, and the trimmed fit is the plane: its RMS is the noise's (within 10 %: the spread of
  // an RMS over ~9000 samples, plus the 3σ trimming's −1.3 %), its depth at the tile within 0.002 mm
  // (σ/√N ≈ 2e-4 mm, times the quadratic's leverage and the first fit's pull towards the outliers).
  Synthetic s = make(plane);
  const cv::Mat truth = truthOf(s);
  cv::RNG rng(11);
  int outliers = 0;
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      cv::Vec3f& p = s.cloud.xyz.at<cv::Vec3f>(v, u);
      const bool outlier = (v * kW + u) % 50 == 0;
      const double dz = outlier ? 1.0 : rng.gaussian(0.02);
      p *= static_cast<float>(1 + dz / p[2]);
      if (outlier && u >= 140 && u < 236 && v >= 90 && v < 186) ++outliers;
    }
  const auto fit = fitLocalSurface(s.cloud, s.cloud.pairs > 0, cv::Rect(180, 130, 16, 16), 40, kF);
  ASSERT_TRUE(fit.has_value());
  ASSERT_GT(outliers, 100);
  const int inliers = fit->samples - outliers;
  EXPECT_LE(fit->kept, inliers);
  EXPECT_GE(fit->kept, static_cast<int>(0.99 * inliers));
  EXPECT_NEAR(fit->rms_mm, 0.02, 0.002);
  EXPECT_NEAR(fit->depthAt(188, 138), truth.at<cv::Vec3f>(138, 188)[2], 0.002);
}

TEST(HoleFillTest, AnIslandOnAFlankIsMeasuredOnTheSurface) {
  // 12 × 12 matched pixels of a 75° flank, 144 px of image. On the surface the 10 × 10 with all four
  // neighbours count 1/cos 75° = 3.9 each and the border 1: 430 px. With a 300-px limit the island is a
  // speckle by its image area and a real surface by its surface area; counted only up to 60° (2 each, 244 px)
  // it is a speckle again.
  const auto island = [] {
    Synthetic s = make(steepPlane);
    s.cloud.pairs.setTo(0);
    s.cloud.pairs(cv::Rect(100, 100, 12, 12)).setTo(1);
    return s;
  };
  Synthetic image_area = island(), surface_area = island(), up_to_60 = island();
  // Neighbours on a 75° flank step by z/f·tan 75° ≈ 0.19 mm: connected with a 0.5 mm step.
  EXPECT_EQ(removeSpeckles(&image_area.cloud, 300, 0.5, 0), 144);
  EXPECT_EQ(removeSpeckles(&surface_area.cloud, 300, 0.5, 75), 0);
  EXPECT_EQ(removeSpeckles(&up_to_60.cloud, 300, 0.5, 60), 144);
}

}  // namespace
}  // namespace mvhsi::recon
