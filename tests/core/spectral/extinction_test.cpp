// SPDX-License-Identifier: Apache-2.0
#include "core/spectral/extinction.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mvhsi::spectral {
namespace {

TEST(ExtinctionTable, ShippedPrahlTableHasKnownValues) {
  const auto t = ExtinctionTable::prahl();
  EXPECT_DOUBLE_EQ(t.minNm(), 250.0);
  EXPECT_DOUBLE_EQ(t.maxNm(), 1000.0);
  EXPECT_EQ(t.wavelengthsNm().size(), 376u);
  // Prahl's table: HbO2 at 250 nm is 106112, Hb 112736 cm^-1/M.
  EXPECT_DOUBLE_EQ(t.hbo2(250.0), 106112.0);
  EXPECT_DOUBLE_EQ(t.hb(250.0), 112736.0);
  // Q bands: HbO2 peaks near 542 and 576 nm with a trough at ~560 nm; Hb peaks near 555 nm.
  EXPECT_GT(t.hbo2(542), t.hbo2(560));
  EXPECT_GT(t.hbo2(576), t.hbo2(560));
  EXPECT_GT(t.hb(556), t.hb(540));
  EXPECT_GT(t.hb(556), t.hb(576));
  // Isosbestic point near 548-550 nm: the two curves cross between 540 and 556.
  EXPECT_LT((t.hbo2(540) - t.hb(540)) * (t.hbo2(556) - t.hb(556)), 0.0);
}

TEST(ExtinctionTable, InterpolatesLinearlyAndRefusesOutside) {
  const auto t = ExtinctionTable::prahl();
  EXPECT_NEAR(t.hbo2(251.0), 0.5 * (106112.0 + 105552.0), 1e-9);
  EXPECT_TRUE(std::isnan(t.hb(200.0)));
  EXPECT_TRUE(std::isnan(t.hb(1001.0)));
}

TEST(ExtinctionTable, NarrowBandAverageTendsToCentreValue) {
  const auto t = ExtinctionTable::prahl();
  const auto narrow = t.gaussianBandAverage(560.0, 0.1, 0.01);
  EXPECT_NEAR(narrow.hbo2 / t.hbo2(560.0), 1.0, 1e-3);
  // A 7 nm band at the 560 nm HbO2 trough averages in the neighbouring peaks: it must come out higher.
  const auto wide = t.gaussianBandAverage(560.0, 7.0);
  EXPECT_GT(wide.hbo2, t.hbo2(560.0));
}

TEST(ExtinctionTable, MalformedCsvNamesTheLine) {
  auto bad = ExtinctionTable::parseCsv("wavelength_nm,hbo2,hb\n500,1,2\n502,abc,3\n", "x.csv");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(bad.status()).find("x.csv: line 3"), std::string::npos) << bad.status();
  auto unordered = ExtinctionTable::parseCsv("500,1,2\n498,1,2\n", "y.csv");
  EXPECT_FALSE(unordered.ok());
}

}  // namespace
}  // namespace mvhsi::spectral
