// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/kinetics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mvhsi::oximetry {
namespace {

// A piecewise-linear course whose figures are known exactly: 70 % for 60 s, falling 10 %/min for 120 s to
// 50 %, then rising 2 %/s for 15 s to the 80 % peak and back down 0.25 %/s to 70 %.
double course(double t) {
  if (t < 60) return 70;
  if (t < 180) return 70 - (t - 60) / 6;
  if (t < 195) return 50 + 2 * (t - 180);
  return std::max(70.0, 80 - 0.25 * (t - 195));
}

std::vector<StO2Sample> sampled(double cadence_s, double end_s, double (*f)(double)) {
  std::vector<StO2Sample> s;
  for (double t = 0; t < end_s - 1e-9; t += cadence_s) s.push_back({t, f(t)});
  return s;
}

TEST(KineticsTest, PiecewiseLinearCourseGivesItsExactFigures) {
  const auto k = occlusionKinetics(sampled(1, 420, course), {60, 180});
  EXPECT_EQ(k.samples, 420);
  EXPECT_DOUBLE_EQ(*k.baseline_pct, 70);
  EXPECT_NEAR(*k.desaturation_slope_pct_per_min, -10, 1e-9);
  EXPECT_NEAR(*k.nadir_pct, 70 - 119.0 / 6, 1e-9);  // the last occlusion sample, at 179 s
  EXPECT_DOUBLE_EQ(*k.time_to_nadir_s, 119);
  EXPECT_DOUBLE_EQ(*k.peak_pct, 80);
  EXPECT_DOUBLE_EQ(*k.time_to_peak_s, 15);
  EXPECT_DOUBLE_EQ(*k.overshoot_pct, 10);
  EXPECT_NEAR(*k.reperfusion_slope_pct_per_min, 120, 3);  // the nadir, 1 s before release, flattens the fit
  // 50 % of the fall (≈ 60.1 %) is regained 5 s after release, 95 % (≈ 69.0 %) after 9.5 s.
  EXPECT_NEAR(*k.time_to_50pct_recovery_s, 5.0, 0.1);
  EXPECT_NEAR(*k.time_to_95pct_recovery_s, 9.5, 0.1);
  EXPECT_NEAR(*k.ischaemic_area_pct_s, 0.5 * 120 * 20, 25);  // the triangle under the baseline
  EXPECT_NEAR(*k.hyperaemic_area_pct_s, 0.5 * 10 * 5 + 0.5 * 10 * 40, 10);
  const auto j = toJson(k);
  EXPECT_DOUBLE_EQ(j["baseline_sto2_pct"].get<double>(), 70);
  EXPECT_TRUE(j.contains("time_to_95pct_recovery_s"));
}

// The same course at the protocols' 10 s cadence: times are good to a cadence, levels to what the cadence
// misses of the extremes.
TEST(KineticsTest, TenSecondCadenceStaysWithinACadenceOfTheTruth) {
  const auto dense = occlusionKinetics(sampled(0.1, 420, course), {60, 180});
  const auto k = occlusionKinetics(sampled(10, 420, course), {60, 180});
  EXPECT_NEAR(*k.baseline_pct, *dense.baseline_pct, 1e-9);
  EXPECT_NEAR(*k.desaturation_slope_pct_per_min, -10, 1e-6);
  EXPECT_NEAR(*k.time_to_nadir_s, *dense.time_to_nadir_s, 10);
  EXPECT_NEAR(*k.nadir_pct, *dense.nadir_pct, 10.0 / 6);
  EXPECT_NEAR(*k.time_to_peak_s, *dense.time_to_peak_s, 10);
  EXPECT_NEAR(*k.peak_pct, *dense.peak_pct, 2.5);
  EXPECT_NEAR(*k.time_to_50pct_recovery_s, *dense.time_to_50pct_recovery_s, 10);
  // The areas lose at most one cadence of the deepest deficit (10 s × 20 %).
  EXPECT_NEAR(*k.ischaemic_area_pct_s, *dense.ischaemic_area_pct_s, 10 * 20);
}

TEST(KineticsTest, MissingPhasesLeaveTheirFiguresEmpty) {
  const auto k = occlusionKinetics(sampled(10, 60, course), {60, 180});
  ASSERT_TRUE(k.baseline_pct);
  EXPECT_FALSE(k.nadir_pct);
  EXPECT_FALSE(k.peak_pct);
  EXPECT_FALSE(k.time_to_50pct_recovery_s);
  EXPECT_TRUE(toJson(k)["peak_sto2_pct"].is_null());
  EXPECT_EQ(occlusionKinetics({}, {60, 180}).samples, 0);
}

}  // namespace
}  // namespace mvhsi::oximetry
