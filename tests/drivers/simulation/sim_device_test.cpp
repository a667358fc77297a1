// SPDX-License-Identifier: Apache-2.0
// What every simulated backend does alike, through the base they share: a disconnect keeps the device gone
// until it is reopened, a closed device refuses with its prefix, the fault knobs come last and stay settable
// during a capture.
#include "drivers/simulation/sim_device.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "drivers/frame_camera/sim_frame_camera.h"
#include "drivers/light_source/sim_lamp.h"
#include "drivers/light_source/sim_light_source.h"
#include "drivers/still_camera/sim_still_camera.h"
#include "drivers/trigger/sim_trigger.h"
#include "drivers/tunable_filter/sim_tunable_filter.h"
#include "tests/drivers/sim_fixture.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

struct Backend {
  std::string name;
  std::function<std::unique_ptr<Device>(simulation::SimWorld&, Clock&)> make;
  std::function<Status(Device&)> operation;  // one operation the fault injector counts
};

template <class D>
D& as(Device& d) {
  return dynamic_cast<D&>(d);
}

std::vector<Backend> backends() {
  return {
      {"dslr",
       [](simulation::SimWorld& w, Clock& c) {
         SimStillCameraConfig config;
         config.image_size = cv::Size(429, 285);
         return std::make_unique<SimStillCamera>(config, w, c);
       },
       [](Device& d) { return as<StillCamera>(d).capture().status(); }},
      {"ccd",
       [](simulation::SimWorld& w, Clock& c) {
         SimFrameCameraConfig config;
         config.sensor = cv::Size(336, 256);
         return std::make_unique<SimFrameCamera>(config, w, c);
       },
       [](Device& d) { return as<FrameCamera>(d).snap(2s).status(); }},
      {"lctf",
       [](simulation::SimWorld& w, Clock& c) {
         return std::make_unique<SimTunableFilter>(SimTunableFilterConfig{}, w, c);
       },
       [](Device& d) { return as<TunableFilter>(d).setWavelength(500); }},
      {"ol490",
       [](simulation::SimWorld& w, Clock& c) {
         return std::make_unique<SimLightSource>(SimLightSourceConfig{}, w, c);
       },
       [](Device& d) { return as<LightSource>(d).setBand(560, 2); }},
      {"lamp",
       [](simulation::SimWorld& w, Clock& c) { return std::make_unique<SimLamp>(SimLampConfig{}, w, c); },
       [](Device& d) { return as<LightSource>(d).setOutput(true); }},
      {"trigger",
       [](simulation::SimWorld& w, Clock& c) {
         return std::make_unique<SimTrigger>(SimTriggerConfig{}, w, c);
       },
       [](Device& d) { return as<Trigger>(d).pulse("ccd_trigger", 1ms); }},
  };
}

class SimDeviceTest : public testing::SimFixture, public ::testing::WithParamInterface<Backend> {
 protected:
  void SetUp() override { device_ = GetParam().make(world_, clock_); }
  Status operate() { return GetParam().operation(*device_); }
  std::unique_ptr<Device> device_;
};

TEST_P(SimDeviceTest, InjectedDisconnectKeepsTheDeviceGoneUntilReopened) {
  ASSERT_TRUE(device_->open().ok());
  ASSERT_TRUE(device_->properties().set("sim_fault", std::string("disconnect")).ok());
  EXPECT_EQ(operate().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(device_->state(), DeviceState::Disconnected);
  EXPECT_EQ(operate().code(), absl::StatusCode::kUnavailable);
  ASSERT_TRUE(device_->open().ok());  // replugged
  EXPECT_TRUE(operate().ok());
}

TEST_P(SimDeviceTest, ClosedDeviceRefusesWithItsPrefix) {
  Status st = operate();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(st), HasSubstr(GetParam().name + " (sim): device is closed"));
  EXPECT_EQ(device_->info().backend, "sim");
  EXPECT_EQ(device_->info().id, GetParam().name);
}

TEST_P(SimDeviceTest, FaultKnobsComeLastAndAreSettableDuringACapture) {
  const auto list = device_->properties().list();
  ASSERT_GE(list.size(), 4u);
  EXPECT_EQ(list[list.size() - 3].name, "sim_fault");
  EXPECT_EQ(list[list.size() - 2].name, "sim_fault_after");
  EXPECT_EQ(list.back().name, "sim_fault_repeat");
  EXPECT_TRUE(list.back().settable_while_busy);
}

INSTANTIATE_TEST_SUITE_P(EveryBackend, SimDeviceTest, ::testing::ValuesIn(backends()),
                         [](const ::testing::TestParamInfo<Backend>& info) { return info.param.name; });

}  // namespace
}  // namespace mvhsi::drivers
