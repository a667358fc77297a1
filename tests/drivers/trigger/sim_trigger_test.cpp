// SPDX-License-Identifier: Apache-2.0
#include "drivers/trigger/sim_trigger.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/drivers/sim_fixture.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

using SimTriggerTest = testing::OpenSimDevice<SimTrigger, SimTriggerConfig>;

TEST_F(SimTriggerTest, PulseRaisesOneEdgeAndTakesItsWidth) {
  const auto t0 = clock_.now();
  ASSERT_TRUE(device_->pulse("dslr_shutter", 5ms).ok());
  EXPECT_EQ(clock_.now() - t0, 5ms);
  EXPECT_EQ(world_.risingEdges("dslr_shutter"), 1u);
  EXPECT_FALSE(std::get<bool>(*device_->properties().get("line_dslr_shutter")));
}

TEST_F(SimTriggerTest, UnknownLineAndWrongDirection) {
  Status st = device_->pulse("flash", 1ms);
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st),
              HasSubstr("configured: dslr_shutter, ccd_trigger, lctf_sync, ccd_exposure_active"));
  EXPECT_EQ(device_->setLine("ccd_exposure_active", true).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(device_->waitEdge("ccd_trigger", 1ms).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(SimTriggerTest, WaitEdgeTimesOutWithoutAnEdgeAndReportsOneThatCame) {
  auto none = device_->waitEdge("ccd_exposure_active", 20ms);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  EXPECT_EQ(clock_.elapsed(), 20ms);
  world_.raiseEdge("ccd_exposure_active", true);
  auto edge = device_->waitEdge("ccd_exposure_active", 20ms);
  ASSERT_TRUE(edge.ok() && edge->has_value());
  EXPECT_EQ((*edge)->line, "ccd_exposure_active");
  EXPECT_EQ((*edge)->edge, Edge::Rising);
}

}  // namespace
}  // namespace mvhsi::drivers
