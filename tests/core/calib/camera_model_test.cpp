// SPDX-License-Identifier: Apache-2.0
#include "core/calib/camera_model.h"

#include <gtest/gtest.h>

#include <random>

namespace mvhsi::calib {
namespace {

CameraModel dslr() {
  CameraModel c;
  c.image_size = {4288, 2848};
  c.K = cv::Matx33d(3272.7, 0, 2150.3, 0, 3273.1, 1418.6, 0, 0, 1);
  c.dist = {-0.11, 0.09, 0.0011, -0.0017, -0.02};
  return c;
}

std::vector<cv::Point3d> randomPoints(int n, double x_lo, double x_hi) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(x_lo, x_hi), uy(-0.4, 0.4);
  std::vector<cv::Point3d> p;
  for (int i = 0; i < n; ++i) {
    const double z = 170.0;
    p.emplace_back(ux(rng) * z, uy(rng) * z, z);
  }
  return p;
}

TEST(CameraModelTest, FlippedViewIsTheMirroredCamera) {
  // A mirror view cut at roi and flipped left–right must equal the real camera looking at the mirrored
  // world (x → −x), to rounding: that is what makes the flipped view a proper camera for stereo.
  const CameraModel cam = dslr();
  const cv::Rect roi(0, 0, 1429, 2848);
  const CameraModel view = cam.cropped(roi).flipped(Flip::kHorizontal);
  const auto pts = randomPoints(200, -0.65, -0.22);  // rays that land in the left third of the sensor
  const auto full = cam.project(pts);
  std::vector<cv::Point3d> mirrored;
  for (const auto& p : pts) mirrored.emplace_back(-p.x, p.y, p.z);
  const auto flipped = view.project(mirrored);
  for (size_t i = 0; i < pts.size(); ++i) {
    const cv::Point2d expect = fullToView(full[i], roi, Flip::kHorizontal);
    EXPECT_NEAR(flipped[i].x, expect.x, 1e-9);
    EXPECT_NEAR(flipped[i].y, expect.y, 1e-9);
    const cv::Point2d back = viewToFull(expect, roi, Flip::kHorizontal);
    EXPECT_NEAR(back.x, full[i].x, 1e-9);
  }
}

TEST(CameraModelTest, VerticalFlipMirrorsCyAndP1) {
  const CameraModel cam = dslr();
  const cv::Rect roi(1429, 0, 1429, 710);
  const CameraModel view = cam.cropped(roi).flipped(Flip::kVertical);
  EXPECT_DOUBLE_EQ(view.cy(), roi.height - 1 - (cam.cy() - roi.y));
  EXPECT_DOUBLE_EQ(view.dist[2], -cam.dist[2]);
  EXPECT_DOUBLE_EQ(view.dist[3], cam.dist[3]);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < 50; ++i) pts.emplace_back(-30 + i, -0.35 * 170 - i * 0.1, 170);
  const auto full = cam.project(pts);
  std::vector<cv::Point3d> mirrored;
  for (const auto& p : pts) mirrored.emplace_back(p.x, -p.y, p.z);
  const auto flipped = view.project(mirrored);
  for (size_t i = 0; i < pts.size(); ++i) {
    const cv::Point2d expect = fullToView(full[i], roi, Flip::kVertical);
    EXPECT_NEAR(flipped[i].x, expect.x, 1e-9);
    EXPECT_NEAR(flipped[i].y, expect.y, 1e-9);
  }
}

TEST(CameraModelTest, ForgettingToMirrorThePrincipalPointMovesTheView) {
  // The pitfall the issue names: keeping cx (instead of W−1−cx) shifts the flipped view by ~2(cx − W/2) px.
  const CameraModel cam = dslr();
  const cv::Rect roi(0, 0, 1429, 2848);
  CameraModel wrong = cam.cropped(roi);
  wrong.dist[3] = -wrong.dist[3];
  const CameraModel right = cam.cropped(roi).flipped(Flip::kHorizontal);
  const cv::Point3d p(40, 10, 170);
  EXPECT_GT(std::abs(wrong.project(p).x - right.project(p).x), 100.0);
}

TEST(CameraModelTest, NormaliseInvertsProject) {
  const CameraModel cam = dslr();
  const auto pts = randomPoints(100, -0.6, 0.6);
  const auto px = cam.project(pts);
  const auto n = cam.normalise(px);
  for (size_t i = 0; i < pts.size(); ++i) {
    // Distortion at the frame corner is ~100 px; iterating to convergence recovers the ray to 1e-9.
    EXPECT_NEAR(n[i].x, pts[i].x / pts[i].z, 1e-9);
    EXPECT_NEAR(n[i].y, pts[i].y / pts[i].z, 1e-9);
  }
}

}  // namespace
}  // namespace mvhsi::calib
