// SPDX-License-Identifier: Apache-2.0
// GpiodTrigger through the FakeGpio seam: line requests, levels and pulses as the chip sees them, edges with
// their kernel timestamps, and the faults of a real board (no chip, a line held by another consumer, the
// chip vanishing).
#include "drivers/trigger/gpiod_trigger.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <thread>

#include "drivers/transport/gpio_chip_fake.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

GpiodTriggerConfig rigLines() {
  GpiodTriggerConfig c;
  c.chip = "gpiochip0";
  c.lines = {
      {.line = {"dslr_shutter", LineDirection::Output, false}, .offset = 17},
      {.line = {"lctf_sync", LineDirection::Output, true}, .kernel_name = "GPIO27"},
      {.line = {"ccd_exposure_active", LineDirection::Input, false}, .offset = 22, .edges = GpioEdges::Both},
  };
  c.where = {{"chip", "rig.yaml:8: devices.trigger.chip"},
             {"lines[0]", "rig.yaml:10: devices.trigger.lines[0]"}};
  return c;
}

class GpiodTriggerTest : public ::testing::Test {
 protected:
  GpiodTriggerTest() : gpio_(std::make_shared<FakeGpio>(clock_)) {
    std::vector<std::string> names(28);
    names[27] = "GPIO27";
    gpio_->addChip("gpiochip0", "pinctrl-bcm2711", 58, names);
  }
  std::unique_ptr<GpiodTrigger> make(GpiodTriggerConfig c = rigLines()) {
    return std::make_unique<GpiodTrigger>(std::move(c), gpio_, clock_);
  }
  VirtualClock clock_;
  std::shared_ptr<FakeGpio> gpio_;
};

TEST_F(GpiodTriggerTest, OpenRequestsEveryLineAsConfigured) {
  auto t = make();
  ASSERT_TRUE(t->open().ok());
  EXPECT_EQ(gpio_->consumer("gpiochip0", 17), "mvhsid");
  EXPECT_TRUE(gpio_->spec("gpiochip0", 17).output);
  EXPECT_TRUE(gpio_->requested("gpiochip0", 27));  // found by its kernel name
  EXPECT_TRUE(gpio_->spec("gpiochip0", 27).active_low);
  EXPECT_FALSE(gpio_->spec("gpiochip0", 22).output);
  EXPECT_EQ(gpio_->spec("gpiochip0", 22).edges, GpioEdges::Both);
  t->close();
  EXPECT_FALSE(gpio_->requested("gpiochip0", 17));
}

TEST_F(GpiodTriggerTest, PulseDrivesTheLineForItsWidth) {
  auto t = make();
  ASSERT_TRUE(t->open().ok());
  ASSERT_TRUE(t->pulse("dslr_shutter", 100ms).ok());
  const auto tr = gpio_->transitions("gpiochip0", 17);
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_TRUE(tr[0].active);
  EXPECT_FALSE(tr[1].active);
  EXPECT_EQ(tr[1].at - tr[0].at, 100ms);
}

TEST_F(GpiodTriggerTest, CloseDrivesAnActiveOutputInactiveBeforeReleasing) {
  auto t = make();
  ASSERT_TRUE(t->open().ok());
  ASSERT_TRUE(t->setLine("lctf_sync", true).ok());
  EXPECT_TRUE(std::get<bool>(*t->properties().get("line_lctf_sync")));
  t->close();
  const auto tr = gpio_->transitions("gpiochip0", 27);
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_FALSE(tr.back().active);
}

TEST_F(GpiodTriggerTest, EdgesCarryTheKernelTimestampAndDirection) {
  auto t = make();
  ASSERT_TRUE(t->open().ok());
  gpio_->injectEdge("gpiochip0", 22, true, 123456789ns);
  gpio_->injectEdge("gpiochip0", 22, false, 223456789ns);
  auto e = t->waitEdge("ccd_exposure_active", 10ms);
  ASSERT_TRUE(e.ok() && *e) << e.status();
  EXPECT_EQ((*e)->edge, Edge::Rising);
  EXPECT_EQ((*e)->timestamp, 123456789ns);
  e = t->waitEdge("ccd_exposure_active", 10ms);
  ASSERT_TRUE(e.ok() && *e);
  EXPECT_EQ((*e)->edge, Edge::Falling);
  EXPECT_EQ((*e)->timestamp, 223456789ns);
  EXPECT_EQ(std::get<int64_t>(*t->properties().get("edges_ccd_exposure_active")), 2);
}

TEST_F(GpiodTriggerTest, AnEdgeFromAnotherThreadEndsTheWait) {
  auto t = make();
  ASSERT_TRUE(t->open().ok());
  std::thread strobe([&] {
    std::this_thread::sleep_for(20ms);
    gpio_->injectEdge("gpiochip0", 22, true, 5ns);
  });
  auto e = t->waitEdge("ccd_exposure_active", 10s);
  strobe.join();
  ASSERT_TRUE(e.ok() && *e) << e.status();
  EXPECT_EQ((*e)->timestamp, 5ns);
}

TEST_F(GpiodTriggerTest, NoEdgeIsNulloptAndCancelIsAborted) {
  auto t = make();
  ASSERT_TRUE(t->open().ok());
  auto e = t->waitEdge("ccd_exposure_active", 30ms);
  ASSERT_TRUE(e.ok());
  EXPECT_FALSE(e->has_value());
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(t->waitEdge("ccd_exposure_active", 10s, stop.get_token()).status().code(),
            absl::StatusCode::kAborted);
}

TEST_F(GpiodTriggerTest, UnknownLineAndWrongDirection) {
  auto t = make();
  ASSERT_TRUE(t->open().ok());
  EXPECT_EQ(t->pulse("flash", 1ms).code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(t->setLine("ccd_exposure_active", true).code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(t->waitEdge("dslr_shutter", 1ms).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(GpiodTriggerTest, NoChipNamesTheKeyAndWhatExists) {
  GpiodTriggerConfig c = rigLines();
  c.chip = "gpiochip7";
  auto t = make(c);
  Status st = t->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), HasSubstr("trigger (gpiod): rig.yaml:8: devices.trigger.chip"));
  EXPECT_THAT(messageOf(st), HasSubstr("no GPIO chip 'gpiochip7'"));
  EXPECT_THAT(messageOf(st), HasSubstr("gpiochip0 [pinctrl-bcm2711] (58 lines)"));
  EXPECT_EQ(t->state(), DeviceState::Error);
}

TEST_F(GpiodTriggerTest, NoChipAtAllSaysSo) {
  FakeGpio empty(clock_);
  Status st = empty.open("gpiochip0").status();
  EXPECT_THAT(messageOf(st), HasSubstr("this machine has no GPIO chip"));
}

TEST_F(GpiodTriggerTest, ABusyLineNamesItsHolderAndReleasesTheOthers) {
  gpio_->occupy("gpiochip0", 17, "pigpiod");
  auto t = make();
  Status st = t->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(messageOf(st), HasSubstr("rig.yaml:10: devices.trigger.lines[0] (dslr_shutter)"));
  EXPECT_THAT(messageOf(st), HasSubstr("held by 'pigpiod'"));
  EXPECT_FALSE(gpio_->requested("gpiochip0", 27));
}

TEST_F(GpiodTriggerTest, AnOffsetPastTheChipIsOutOfRange) {
  GpiodTriggerConfig c = rigLines();
  c.lines[0].offset = 99;
  EXPECT_EQ(make(c)->open().code(), absl::StatusCode::kOutOfRange);
}

TEST_F(GpiodTriggerTest, AVanishedChipDisconnectsAndReopenRecovers) {
  auto t = make();
  ASSERT_TRUE(t->open().ok());
  gpio_->vanish("gpiochip0");
  Status st = t->pulse("dslr_shutter", 1ms);
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(messageOf(st), HasSubstr("trigger (gpiod): gpiochip0: No such device"));
  EXPECT_EQ(t->state(), DeviceState::Disconnected);
  EXPECT_EQ(t->setLine("dslr_shutter", true).code(), absl::StatusCode::kUnavailable);
  std::vector<std::string> names(28);
  names[27] = "GPIO27";
  gpio_->addChip("gpiochip0", "pinctrl-bcm2711", 58, names);  // plugged back in
  ASSERT_TRUE(t->open().ok());
  EXPECT_TRUE(t->pulse("dslr_shutter", 1ms).ok());
  EXPECT_EQ(gpio_->transitions("gpiochip0", 17).size(), 2u);
}

}  // namespace
}  // namespace mvhsi::drivers
