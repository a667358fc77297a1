// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/sim_tunable_filter.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/drivers/sim_fixture.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

using SimTunableFilterTest = testing::OpenSimDevice<SimTunableFilter, SimTunableFilterConfig>;

TEST_F(SimTunableFilterTest, BusyUntilSettledAndWaitSettledWaitsExactlyTheSettleTime) {
  ASSERT_TRUE(device_->setWavelength(600).ok());
  EXPECT_TRUE(*device_->busy());
  EXPECT_DOUBLE_EQ(*device_->wavelength(), 600);
  const auto t0 = clock_.now();
  ASSERT_TRUE(device_->waitSettled(1s).ok());
  EXPECT_EQ(clock_.now() - t0, 50ms);
  EXPECT_FALSE(*device_->busy());
  EXPECT_EQ(device_->typicalSettle(), 50ms);
  EXPECT_DOUBLE_EQ(world_.opticalPath().filter->centre_nm, 600);
  EXPECT_DOUBLE_EQ(world_.opticalPath().filter->fwhm_nm, 7);
}

TEST_F(SimTunableFilterTest, OutOfRangeNamesTheRange) {
  Status st = device_->setWavelength(760);
  EXPECT_EQ(st.code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(messageOf(st),
              HasSubstr("lctf (sim): wavelength 760 nm outside the filter's range [400, 720] nm"));
}

TEST_F(SimTunableFilterTest, WaitSettledShorterThanTheSettleTimeTimesOut) {
  ASSERT_TRUE(device_->setWavelength(500).ok());
  EXPECT_EQ(device_->waitSettled(10ms).code(), absl::StatusCode::kDeadlineExceeded);
}

TEST_F(SimTunableFilterTest, InjectedTimeoutAndDisconnect) {
  ASSERT_TRUE(device_->properties().set("sim_fault", std::string("timeout")).ok());
  const auto t0 = clock_.now();
  Status st = device_->setWavelength(500);
  EXPECT_EQ(st.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_THAT(messageOf(st), HasSubstr("'W 500.000'"));
  EXPECT_EQ(clock_.now() - t0, 600ms);  // the serial answer timeout
  ASSERT_TRUE(device_->properties().set("sim_fault", std::string("disconnect")).ok());
  EXPECT_EQ(device_->setWavelength(500).code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(device_->wavelength().status().code(), absl::StatusCode::kUnavailable);
}

TEST_F(SimTunableFilterTest, TakingTheFilterOutOfThePathRemovesItsPassband) {
  ASSERT_TRUE(device_->properties().set("in_path", false).ok());
  EXPECT_FALSE(world_.opticalPath().filter.has_value());
  ASSERT_TRUE(device_->properties().set("in_path", true).ok());
  EXPECT_TRUE(world_.opticalPath().filter.has_value());
}

TEST_F(SimTunableFilterTest, PassbandIsTheFilterFwhm) {
  Passband p = device_->passband(550);
  EXPECT_DOUBLE_EQ(p.fwhm_nm, 7);
  EXPECT_NEAR(p.transmission(553.5) / p.transmission(550), 0.5, 1e-9);
}

}  // namespace
}  // namespace mvhsi::drivers
