// SPDX-License-Identifier: Apache-2.0
#include "core/metrology/axial.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace mvhsi::metrology {
namespace {

// Fitted planes of a board tilted by 4° stepped along z, with points scattered by `noise`.
std::vector<PlaneFit> series(const std::vector<double>& z, double noise, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-15, 15);
  std::normal_distribution<double> e(0, noise);
  cv::Vec3d n(std::sin(0.07), 0, -std::cos(0.07));
  std::vector<PlaneFit> out;
  for (double dz : z) {
    std::vector<cv::Point3d> p;
    for (int i = 0; i < 400; ++i) {
      const double x = u(rng), y = u(rng);
      const double zz = 170 + dz + x * std::tan(0.07) + e(rng) / std::cos(0.07);
      p.emplace_back(x, y, zz);
    }
    out.push_back(fitPlane(p).value());
  }
  return out;
}

TEST(AxialSeriesTest, HalfMillimetreStepsAreResolvedWithSmallErrors) {
  std::vector<double> z;
  for (int i = 0; i < 15; ++i) z.push_back(-3.5 + 0.5 * i);
  auto s = analyseAxialSeries(series(z, 0.01, 1), z);
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->steps.size(), 14u);
  EXPECT_TRUE(s->all_resolved);
  EXPECT_TRUE(s->monotonic);
  // Each plane's offset has σ ≈ 0.01/sqrt(400) = 0.0005 mm; a step, √2 of that: 0.003 mm is 4σ.
  EXPECT_LT(s->max_abs_error_mm, 0.003);
  // The stage moves along z; the planes' normal is tilted by 4°, so the nominal step along it is 0.5·cos 4°
  // (to the fitted normal's error, ~1e-4 rad: 0.5·sin(0.07)·1e-4 ≈ 4e-6 mm).
  EXPECT_NEAR(s->steps[0].nominal_mm, 0.5 * std::cos(0.07), 1e-5);
}

TEST(AxialSeriesTest, StepsBelowTheScatterAreNotResolved) {
  std::vector<double> z = {0, 0.02, 0.04, 0.06};
  auto s = analyseAxialSeries(series(z, 0.05, 2), z);
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE(s->all_resolved);
  for (const auto& st : s->steps) EXPECT_LT(st.separation_sigma, 3.0);
  EXPECT_FALSE(analyseAxialSeries(series({0}, 0.01, 3), {0}).ok());
  EXPECT_FALSE(analyseAxialSeries(series({0, 1}, 0.01, 3), {0}).ok());
}

}  // namespace
}  // namespace mvhsi::metrology
