// SPDX-License-Identifier: Apache-2.0
// The tuning state both serial LCTF backends keep: range checks, the armed-sequence rule, and settling as the
// configured time after each change (the settle_ms property takes effect on the next change), on a
// VirtualClock.
#include "drivers/tunable_filter/lctf_state.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using Code = absl::StatusCode;

struct LctfStateTest : ::testing::Test {
  VirtualClock clock;
  DeviceCore core{DeviceInfo{.id = "lctf", .kind = DeviceKind::TunableFilter, .backend = "varispec"}};
  LctfState state{core, clock, FilterRange{.min_nm = 400, .max_nm = 720, .fwhm_nm = 10}, 50.0, 0.4};
  PropertySet& props = core.properties();
  std::vector<double> tuned_by_property;

  void SetUp() override {
    state.addProperties(props,
                        [this](double nm) {
                          tuned_by_property.push_back(nm);
                          return OkStatus();
                        },
                        {.range_query = "V?",
                         .identity_query = "V?",
                         .serial_what = "serial number",
                         .fwhm_what = "passband FWHM",
                         .sequence_what = "stepping on TTL Sync"});
  }
};

TEST_F(LctfStateTest, OpenReplacesTheConfiguredRangeAndChecksAgainstIt) {
  EXPECT_TRUE(state.checkRange(720).ok());
  state.opened({.min_nm = 650, .max_nm = 1100, .serial = "VS-123", .firmware = "2.01", .wavelength_nm = 800});
  EXPECT_EQ(state.range().max_nm, 1100);
  EXPECT_EQ(state.range().fwhm_nm, 10);  // the config's: the controller does not report it
  const Status below = state.checkRange(600);
  EXPECT_EQ(below.code(), Code::kOutOfRange);
  EXPECT_THAT(below.message(), HasSubstr("lctf (varispec): wavelength 600 nm outside the filter's range"));
  EXPECT_EQ(std::get<std::string>(*props.get("device_serial")), "VS-123");
  EXPECT_EQ(*state.commandedUnlessArmed(), 800);
  EXPECT_EQ(state.checkSequence({}, 128, "a palette", "bands").code(), Code::kInvalidArgument);
  EXPECT_THAT(state.checkSequence(std::vector<double>(129, 700), 128, "a palette", "bands").message(),
              HasSubstr("a palette holds 1 to 128 bands, got 129"));
  EXPECT_EQ(state.checkSequence({700, 1200}, 128, "a palette", "bands").code(), Code::kOutOfRange);
}

TEST_F(LctfStateTest, SettlesTheConfiguredTimeAfterEachChange) {
  state.tuned(540);
  EXPECT_TRUE(state.settling());
  EXPECT_EQ(std::get<bool>(*props.get("settling")), true);
  ASSERT_TRUE(state.waitSettled(clock.now() + 1s, 1s, {}).ok());
  EXPECT_EQ(clock.sleeps().back(), 50ms);
  EXPECT_FALSE(state.settling());

  ASSERT_TRUE(props.set("settle_ms", PropertyValue(120.0)).ok());
  EXPECT_EQ(state.typicalSettle(), 120ms);
  state.tuned(560);
  const Status st = state.waitSettled(clock.now() + 100ms, 100ms, {});
  EXPECT_EQ(st.code(), Code::kDeadlineExceeded);
  EXPECT_THAT(st.message(), HasSubstr("still settling (settle_ms 120) after 100 ms"));
}

TEST_F(LctfStateTest, AnArmedSequenceRefusesCommandsUntilDisarmed) {
  state.tuned(520, /*armed=*/true);
  EXPECT_FALSE(state.commandedUnlessArmed().has_value());
  const Status st = state.refuseWhileArmed("TTL Sync");
  EXPECT_EQ(st.code(), Code::kFailedPrecondition);
  EXPECT_THAT(st.message(), HasSubstr("armed (TTL Sync)"));
  state.disarmed(600.0);
  EXPECT_TRUE(state.refuseWhileArmed("TTL Sync").ok());
  EXPECT_EQ(*state.commandedUnlessArmed(), 600);
  ASSERT_TRUE(props.set("wavelength_nm", PropertyValue(610.0)).ok());
  EXPECT_EQ(tuned_by_property, std::vector<double>{610.0});
}

}  // namespace
}  // namespace mvhsi::drivers
