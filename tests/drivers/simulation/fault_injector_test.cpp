// SPDX-License-Identifier: Apache-2.0
#include "drivers/simulation/fault_injector.h"

#include <gtest/gtest.h>

namespace mvhsi::drivers::simulation {
namespace {

TEST(FaultInjectorTest, FiresOnceAfterTheConfiguredNumberOfOperations) {
  FaultInjector f(true);
  f.arm(Fault::Timeout, 2);
  EXPECT_EQ(f.next(), Fault::None);
  EXPECT_EQ(f.next(), Fault::None);
  EXPECT_EQ(f.next(), Fault::Timeout);
  EXPECT_EQ(f.next(), Fault::None);  // one-shot
}

TEST(FaultInjectorTest, RepeatKeepsFiring) {
  FaultInjector f(true);
  f.arm(Fault::BadFrame, 0, true);
  EXPECT_EQ(f.next(), Fault::BadFrame);
  EXPECT_EQ(f.next(), Fault::BadFrame);
}

TEST(FaultInjectorTest, ArmedThroughPropertiesAsATestWouldMidSweep) {
  FaultInjector f(false);
  PropertySet p;
  f.registerProperties(p);
  ASSERT_TRUE(p.set("sim_fault_after", int64_t{1}).ok());
  ASSERT_TRUE(p.set("sim_fault", std::string("disconnect")).ok());
  EXPECT_TRUE(p.find("sim_fault")->settable_while_busy);
  // A filter has no frames: bad_frame is not offered.
  EXPECT_EQ(p.set("sim_fault", std::string("bad_frame")).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(f.next(), Fault::None);
  EXPECT_EQ(f.next(), Fault::Disconnect);
  EXPECT_EQ(std::get<std::string>(*p.get("sim_fault")), "none");
}

}  // namespace
}  // namespace mvhsi::drivers::simulation
