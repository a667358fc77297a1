// SPDX-License-Identifier: Apache-2.0
// GpioLamp through the FakeGpio seam: the relay line follows setOutput, warm-up and cool-down are waited
// for, close() switches the lamp off, and a vanished chip disconnects the lamp.
#include "drivers/light_source/gpio_lamp.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "drivers/transport/gpio_chip_fake.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

class GpioLampTest : public ::testing::Test {
 protected:
  GpioLampTest() : gpio_(std::make_shared<FakeGpio>(clock_)) {
    gpio_->addChip("gpiochip0", "pinctrl-bcm2711", 58, {"ID_SDA", "ID_SCL", "SDA1", "SCL1", "RELAY"});
    config_.offset = 4;
    config_.active_low = true;
    config_.warmup_ms = 1500;
    config_.cooldown_ms = 400;
    config_.where = {{"line", "lamp.yaml:6: devices.lamp.line"}};
  }
  VirtualClock clock_;
  std::shared_ptr<FakeGpio> gpio_;
  GpioLampConfig config_;
};

TEST_F(GpioLampTest, RelayFollowsOutputAndWarmUpIsWaited) {
  GpioLamp lamp(config_, gpio_, clock_);
  ASSERT_TRUE(lamp.open().ok());
  EXPECT_TRUE(gpio_->spec("gpiochip0", 4).active_low);
  EXPECT_FALSE(lamp.range().tunable);
  const auto t0 = clock_.now();
  ASSERT_TRUE(lamp.setOutput(true).ok());
  ASSERT_TRUE(lamp.waitSettled(5s).ok());
  EXPECT_EQ(clock_.now() - t0, 1500ms);
  EXPECT_TRUE(*lamp.outputOn());
  EXPECT_GT(lamp.emittedSpectrum().values.at(300), 0.5);  // 680 nm of a 3200 K lamp
  ASSERT_TRUE(lamp.setOutput(false).ok());
  EXPECT_EQ(lamp.waitSettled(100ms).code(), absl::StatusCode::kDeadlineExceeded);  // cool-down is 400 ms
  const auto tr = gpio_->transitions("gpiochip0", 4);
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_TRUE(tr[0].active);
  EXPECT_FALSE(tr[1].active);
  EXPECT_EQ(lamp.emittedSpectrum().values.at(300), 0.0);
}

TEST_F(GpioLampTest, CloseSwitchesTheLampOff) {
  {
    GpioLamp lamp(config_, gpio_, clock_);
    ASSERT_TRUE(lamp.open().ok());
    ASSERT_TRUE(lamp.setOutput(true).ok());
  }
  const auto tr = gpio_->transitions("gpiochip0", 4);
  ASSERT_FALSE(tr.empty());
  EXPECT_FALSE(tr.back().active);
  EXPECT_FALSE(gpio_->requested("gpiochip0", 4));
}

TEST_F(GpioLampTest, BandsAreRefused) {
  GpioLamp lamp(config_, gpio_, clock_);
  ASSERT_TRUE(lamp.open().ok());
  EXPECT_EQ(lamp.setBand(550, 10).code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(GpioLampTest, AnUnknownLineNameNamesTheKey) {
  config_.offset.reset();
  config_.line_name = "LAMP";
  GpioLamp lamp(config_, gpio_, clock_);
  Status st = lamp.open();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st),
              HasSubstr("lamp (gpio): lamp.yaml:6: devices.lamp.line: gpiochip0: no line named 'LAMP'"));
  config_.line_name = "RELAY";
  GpioLamp by_name(config_, gpio_, clock_);
  EXPECT_TRUE(by_name.open().ok());
  EXPECT_TRUE(gpio_->requested("gpiochip0", 4));
}

TEST_F(GpioLampTest, AVanishedChipDisconnects) {
  GpioLamp lamp(config_, gpio_, clock_);
  ASSERT_TRUE(lamp.open().ok());
  gpio_->vanish("gpiochip0");
  EXPECT_EQ(lamp.setOutput(true).code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(lamp.state(), DeviceState::Disconnected);
  EXPECT_EQ(lamp.open().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace mvhsi::drivers
