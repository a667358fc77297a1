// SPDX-License-Identifier: Apache-2.0
#include "drivers/common/spectrum.h"

#include <gtest/gtest.h>

namespace mvhsi::drivers {
namespace {

TEST(SpectrumTest, InterpolatesLinearlyAndIsZeroOutsideTheGrid) {
  Spectrum s{.start_nm = 400, .step_nm = 10, .values = {0.0, 1.0, 0.5}};
  EXPECT_DOUBLE_EQ(s.endNm(), 420.0);
  EXPECT_DOUBLE_EQ(s.at(405), 0.5);
  EXPECT_DOUBLE_EQ(s.at(415), 0.75);
  EXPECT_DOUBLE_EQ(s.at(420), 0.5);
  EXPECT_DOUBLE_EQ(s.at(399), 0.0);
  EXPECT_DOUBLE_EQ(s.at(421), 0.0);
}

TEST(PassbandTest, HalfMaximumAtHalfTheFwhm) {
  Passband p{.centre_nm = 560, .fwhm_nm = 7, .peak_transmission = 0.4};
  EXPECT_DOUBLE_EQ(p.transmission(560), 0.4);
  // The definition of FWHM: half the peak at ±FWHM/2 (exact for the Gaussian up to rounding).
  EXPECT_NEAR(p.transmission(563.5), 0.2, 1e-12);
  EXPECT_NEAR(p.transmission(556.5), 0.2, 1e-12);
  EXPECT_LT(p.transmission(580), 1e-6);
}

}  // namespace
}  // namespace mvhsi::drivers
