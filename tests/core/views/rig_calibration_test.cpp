// SPDX-License-Identifier: Apache-2.0
// The joint mirror adjustment on corners made by hand (projectPoints of reflected board corners).
// Acceptance on rendered images is in tests/core/views/rig_sim_test.cpp.
#include "core/views/rig_calibration.h"

#include <gtest/gtest.h>

#include "tests/core/views/synthetic_rig.h"

namespace mvhsi::views {
namespace {

using mvhsi::testing::boardPoses;
using mvhsi::testing::observe;
using mvhsi::testing::paperRig;

class RigAdjustmentTest : public ::testing::Test {
 protected:
  void SetUp() override {
    truth_ = paperRig();
    layout_ = computeLayout(truth_.camera, truth_.mirrors, truth_.tube);
  }
  mvhsi::testing::SyntheticRig truth_;
  ViewLayout layout_;
  calib::BoardSpec board_{9, 8, 5.0};
};

TEST_F(RigAdjustmentTest, RecoversMirrorsAndBaselinesFromNoisyCorners) {
  const auto poses = boardPoses(board_, 15, 11);
  const double noise = 0.05;  // px: sub-pixel corners on clean renders
  const auto obs = observe(truth_, layout_, board_, poses, noise, 5);
  std::vector<std::string> names;
  for (size_t i = 0; i < poses.size(); ++i) names.push_back("shot" + std::to_string(i));
  RigCalibrationOptions o;
  o.camera = truth_.camera;
  o.tube_far_mm = truth_.tube.far_mm;
  auto cal = calibrateRigFromCorners(obs, names, truth_.camera.image_size, board_, o);
  ASSERT_TRUE(cal.ok()) << cal.status();
  // The fit should explain the corners to their noise: RMS of 2-D residuals ≈ σ·√2.
  EXPECT_NEAR(cal->rig.rms_px, noise * std::sqrt(2.0), 0.2 * noise * std::sqrt(2.0));
  for (View v : kMirrorViews) {
    const int m = mirrorIndex(v);
    const double tilt = calib::angleMrad(cal->rig.mirrors[m].normal, truth_.mirrors[m].normal);
    const double dbase = cal->rig.baselineMm(v) - 2 * truth_.mirrors[m].distance_mm;
    // The bars are 0.3 mrad and 0.02 mm; with 0.05 px corners the adjustment's own 1-σ is far below,
    // and the error must agree with that σ (within 4σ) — a biased model would not.
    EXPECT_LT(tilt, 0.3) << viewName(v);
    EXPECT_LT(std::abs(dbase), 0.02) << viewName(v);
    EXPECT_LT(tilt, 4 * cal->sigma[m].normal_mrad + 1e-3) << viewName(v);
    EXPECT_LT(std::abs(dbase), 4 * cal->sigma[m].baseline_mm + 1e-4) << viewName(v);
    const auto& pr = cal->rig.pairs[m];
    EXPECT_GE(pr.shots_used, 3) << viewName(v);
    EXPECT_LT(pr.epipolar_rms_px, 3 * noise) << viewName(v);
    // The paper-style free 6-DOF calibration of the same pair agrees and finds an almost pure reflection.
    ASSERT_TRUE(pr.free_stereo_ok) << viewName(v);
    EXPECT_NEAR(pr.free_baseline_mm, cal->rig.baselineMm(v), 0.1) << viewName(v);
    EXPECT_LT(pr.free_reflection_residual_mrad, 1.0) << viewName(v);
  }
  // Top/bottom views are cut by the sensor: those pairs report partly visible boards.
  EXPECT_GT(cal->rig.pairs[mirrorIndex(View::kTop)].partial_shots, 0);
}

TEST_F(RigAdjustmentTest, EstimatesTheLensTooWhenNoMonoCalibrationIsGiven) {
  const auto poses = boardPoses(board_, 15, 21);
  const auto obs = observe(truth_, layout_, board_, poses, 0.05, 6);
  std::vector<std::string> names(poses.size(), "s");
  RigCalibrationOptions o;
  o.tube_far_mm = truth_.tube.far_mm;
  auto cal = calibrateRigFromCorners(obs, names, truth_.camera.image_size, board_, o);
  ASSERT_TRUE(cal.ok()) << cal.status();
  // All five views together cover the whole sensor, so the lens is determined well.
  EXPECT_NEAR(cal->rig.camera.fx(), truth_.camera.fx(), 5e-4 * truth_.camera.fx());
  for (View v : kMirrorViews)
    EXPECT_NEAR(cal->rig.baselineMm(v), 2 * truth_.mirrors[mirrorIndex(v)].distance_mm, 0.05) << viewName(v);
}

TEST_F(RigAdjustmentTest, TooFewShotsForAPairIsReportedByName) {
  const auto poses = boardPoses(board_, 2, 3);
  const auto obs = observe(truth_, layout_, board_, poses, 0.05, 7);
  RigCalibrationOptions o;
  o.camera = truth_.camera;
  o.tube_far_mm = truth_.tube.far_mm;
  auto cal = calibrateRigFromCorners(obs, {"a", "b"}, truth_.camera.image_size, board_, o);
  EXPECT_EQ(cal.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(messageOf(cal.status()).find("pair centre–"), std::string::npos) << cal.status();
}

}  // namespace
}  // namespace mvhsi::views
