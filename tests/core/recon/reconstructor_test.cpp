// SPDX-License-Identifier: Apache-2.0
// Dense reconstruction of ray-traced scenes of the hand-made rig at quarter resolution (1072×712: f = 818 px,
// so one pixel of disparity is 170²/(818·70) ≈ 0.50 mm of depth). Acceptance at full resolution on the
// simulated rig is in sim_acceptance_test.cpp.
#include "core/recon/reconstructor.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/core/recon/synthetic_scene.h"

namespace mvhsi::recon {
namespace {

using mvhsi::testing::PlaneSurface;

struct Errors {
  double rms_mm = 0;
  double coverage = 0;
  int n = 0;
};

// Depth error of every valid cloud point against the surface along the same ray.
Errors compare(const Reconstruction& r, const views::Rig& rig, const mvhsi::testing::Surface& s) {
  const calib::CameraModel cam = rig.viewCamera(views::View::kCentre);
  const cv::Mat mask = rig.layout.viewMask(views::View::kCentre);
  Errors e;
  double s2 = 0;
  int centre = 0;
  std::vector<cv::Point2d> px;
  std::vector<cv::Vec3f> pts;
  for (int v = 0; v < mask.rows; ++v)
    for (int u = 0; u < mask.cols; ++u) {
      if (!mask.at<uint8_t>(v, u)) continue;
      ++centre;
      if (!r.cloud.valid(u, v)) continue;
      px.emplace_back(u, v);
      pts.push_back(r.cloud.xyz.at<cv::Vec3f>(v, u));
    }
  const auto n = cam.normalise(px);
  for (size_t k = 0; k < px.size(); ++k) {
    cv::Vec3d d(n[k].x, n[k].y, 1);
    const double t = s.intersect({0, 0, 0}, d / cv::norm(d));
    const double z_true = (d / cv::norm(d))[2] * t;
    s2 += (pts[k][2] - z_true) * (pts[k][2] - z_true);
    ++e.n;
  }
  e.rms_mm = e.n ? std::sqrt(s2 / e.n) : 0;
  e.coverage = centre ? double(e.n) / centre : 0;
  return e;
}

class ReconstructorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    rig_ = new views::Rig(mvhsi::testing::rigOf(mvhsi::testing::scaledPaperRig(4.0), 160.3, 185.0));
    plane_ = new PlaneSurface(cv::Vec3d(-0.08, 0.05, 1.0), 170.0);
    image_ = new cv::Mat(mvhsi::testing::renderMultiview(*rig_, *plane_, 1.5, 3));
  }
  static void TearDownTestSuite() {
    delete rig_;
    delete plane_;
    delete image_;
  }
  static views::Rig* rig_;
  static PlaneSurface* plane_;
  static cv::Mat* image_;
};
views::Rig* ReconstructorTest::rig_ = nullptr;
PlaneSurface* ReconstructorTest::plane_ = nullptr;
cv::Mat* ReconstructorTest::image_ = nullptr;

TEST_F(ReconstructorTest, TiltedPlaneIsRecoveredAcrossTheCentreView) {
  ReconstructionOptions o;
  auto rec = Reconstructor::create(*rig_, o);
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto r = (*rec)->reconstruct(*image_);
  ASSERT_TRUE(r.ok()) << r.status();
  const Errors e = compare(*r, *rig_, *plane_);
  RecordProperty("rms_mm", std::to_string(e.rms_mm));
  std::printf("plane: rms %.4f mm, coverage %.3f\n", e.rms_mm, e.coverage);
  for (const auto& p : r->pairs)
    std::printf("  %s: valid %.3f coverage %.3f inliers %.3f d=[%d,+%d] rect %dx%d match %.0f ms\n",
                std::string(views::viewName(p.view)).c_str(), p.valid_fraction, p.centre_coverage,
                p.inlier_fraction, p.min_disparity, p.num_disparities, p.rectified_size.width,
                p.rectified_size.height, p.match_ms);
  // Sub-pixel NCC on a well-textured plane with 1.5 DN noise reaches ~0.1 px per pair; four pairs fused:
  // 0.2 px (0.1 mm here) is a generous bound that a sign or offset error would exceed by far.
  EXPECT_LT(e.rms_mm, 0.10);
  EXPECT_GT(e.coverage, 0.90);
  ASSERT_EQ(r->pairs.size(), 4u);
  for (const auto& p : r->pairs) {
    // Every pair sees the target; the top/bottom views are cut by the sensor and cover about half of it.
    const bool vertical = p.view == views::View::kTop || p.view == views::View::kBottom;
    EXPECT_GT(p.centre_coverage, vertical ? 0.3 : 0.8) << views::viewName(p.view);
    EXPECT_GT(p.inlier_fraction, 0.95) << views::viewName(p.view);
    EXPECT_NEAR(p.baseline_mm, rig_->baselineMm(p.view), 1e-9);
  }
  // Each pair alone is unbiased too (a wrong flip or principal point would shift one pair by millimetres).
  for (size_t k = 0; k < r->pair_depth_mm.size(); ++k) {
    Reconstruction single = *r;
    cv::Mat z = r->pair_depth_mm[k];
    double s = 0;
    int n = 0;
    const calib::CameraModel cam = rig_->viewCamera(views::View::kCentre);
    for (int v = 0; v < z.rows; v += 7)
      for (int u = 0; u < z.cols; u += 7) {
        if (!std::isfinite(z.at<float>(v, u))) continue;
        const auto ray = cam.normalise({cv::Point2d(u, v)})[0];
        cv::Vec3d d(ray.x, ray.y, 1);
        d /= cv::norm(d);
        s += z.at<float>(v, u) - d[2] * plane_->intersect({0, 0, 0}, d);
        ++n;
      }
    ASSERT_GT(n, 100);
    EXPECT_LT(std::abs(s / n), 0.05) << views::viewName(r->pairs[k].view);
  }
  // Mesh and normals: the plane's normal is (−0.08, 0.05, 1) normalised, facing the camera.
  EXPECT_GT(r->mesh.faces.size(), 100000u);
  const cv::Vec3f nn = r->cloud.normals.at<cv::Vec3f>(r->cloud.xyz.rows / 2, r->cloud.xyz.cols / 2);
  cv::Vec3d truth = -plane_->n;
  EXPECT_GT(truth.dot(cv::Vec3d(nn[0], nn[1], nn[2])), 0.99);
}

TEST_F(ReconstructorTest, SgbmBaselineRunsThroughTheSameInterface) {
  ReconstructionOptions o;
  o.matcher = "opencv-sgbm";
  auto rec = Reconstructor::create(*rig_, o);
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto r = (*rec)->reconstruct(*image_);
  ASSERT_TRUE(r.ok()) << r.status();
  const Errors e = compare(*r, *rig_, *plane_);
  std::printf("sgbm plane: rms %.4f mm, coverage %.3f\n", e.rms_mm, e.coverage);
  // SGBM's 1/16 px disparities: coarser, but the geometry (rectification, triangulation, fusion) is shared.
  EXPECT_LT(e.rms_mm, 0.3);
  EXPECT_GT(e.coverage, 0.8);
}

// A mirror view that shows nothing (a covered or fogged mirror, a view cut off): that pair contributes no
// depth, and the other three still reconstruct the surface — the shot is not lost.
TEST_F(ReconstructorTest, ADarkMirrorViewCostsOnlyItsPair) {
  cv::Mat shot = image_->clone();
  shot(rig_->layout.roi[static_cast<size_t>(views::viewIndex(views::View::kLeft))]).setTo(cv::Scalar::all(0));
  auto rec = Reconstructor::create(*rig_, {});
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto r = (*rec)->reconstruct(shot);
  ASSERT_TRUE(r.ok()) << r.status();
  for (const auto& p : r->pairs) {
    const bool vertical = p.view == views::View::kTop || p.view == views::View::kBottom;
    if (p.view == views::View::kLeft)
      EXPECT_LT(p.centre_coverage, 0.02) << "a black view matched";
    else
      EXPECT_GT(p.centre_coverage, vertical ? 0.3 : 0.8) << views::viewName(p.view);
  }
  const Errors e = compare(*r, *rig_, *plane_);
  // Three pairs instead of four: √(4/3) more noise than the 4-pair case, still far inside its 0.1 mm bound.
  EXPECT_GT(e.coverage, 0.9);
  EXPECT_LT(e.rms_mm, 0.10);
}

TEST_F(ReconstructorTest, BadInputsAreClearErrors) {
  ReconstructionOptions o;
  auto rec = Reconstructor::create(*rig_, o);
  ASSERT_TRUE(rec.ok());
  auto wrong = (*rec)->reconstruct(cv::Mat(100, 200, CV_8UC3));
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(wrong.status()).find("200×100"), std::string::npos) << wrong.status();
  o.matcher = "no-such-matcher";
  EXPECT_EQ(Reconstructor::create(*rig_, o).status().code(), absl::StatusCode::kNotFound);
  o.matcher = "ncc";
  o.window = 4;
  EXPECT_EQ(Reconstructor::create(*rig_, o).status().code(), absl::StatusCode::kInvalidArgument);
  o.window = 11;
  o.z_min_mm = 190;
  o.z_max_mm = 180;
  EXPECT_EQ(Reconstructor::create(*rig_, o).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mvhsi::recon
