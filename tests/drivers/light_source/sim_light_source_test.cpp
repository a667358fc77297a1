// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/sim_light_source.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "drivers/frame_camera/sim_frame_camera.h"
#include "drivers/light_source/sim_lamp.h"
#include "tests/drivers/sim_fixture.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

using SimLightSourceTest = testing::OpenSimDevice<SimLightSource, SimLightSourceConfig>;

TEST_F(SimLightSourceTest, BandIsEmittedAfterTheSwitchingTime) {
  ASSERT_TRUE(device_->setOutput(true).ok());
  ASSERT_TRUE(device_->waitSettled(1s).ok());
  ASSERT_TRUE(device_->setBand(560, 2).ok());
  // Until then the previous 550 nm / 10 nm FWHM band stays: 1/16 of its peak at 10 nm = 2 half-widths.
  EXPECT_NEAR(world_.opticalPath().illumination.at(560), 0.0625, 1e-6);
  const auto t0 = clock_.now();
  ASSERT_TRUE(device_->waitSettled(1s).ok());
  EXPECT_EQ(clock_.now() - t0, 50ms);
  EXPECT_NEAR(world_.opticalPath().illumination.at(560), 1.0, 1e-9);
  EXPECT_NEAR(world_.opticalPath().illumination.at(561), 0.5, 1e-9);  // FWHM 2 nm
  Spectrum e = device_->emittedSpectrum();
  EXPECT_NEAR(e.at(560), 1.0, 1e-9);
}

TEST_F(SimLightSourceTest, RejectsOutOfRangeAndTooNarrowBands) {
  Status st = device_->setBand(800, 2);
  EXPECT_EQ(st.code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(messageOf(st), HasSubstr("ol490 (sim)"));
  EXPECT_EQ(device_->setBand(560, 1).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(device_->setBand(560, 2, 1.5).code(), absl::StatusCode::kOutOfRange);
}

TEST_F(SimLightSourceTest, ArbitrarySpectrumAndOff) {
  Spectrum flat{.start_nm = 380, .step_nm = 5, .values = std::vector<double>(81, 0.8)};
  ASSERT_TRUE(device_->setSpectrum(flat).ok());
  ASSERT_TRUE(device_->setOutput(true).ok());
  ASSERT_TRUE(device_->waitSettled(1s).ok());
  EXPECT_NEAR(world_.opticalPath().illumination.at(700), 0.8, 1e-9);
  ASSERT_TRUE(device_->setOutput(false).ok());
  ASSERT_TRUE(device_->waitSettled(1s).ok());
  EXPECT_TRUE(world_.opticalPath().illumination.empty());
  EXPECT_DOUBLE_EQ(device_->emittedSpectrum().at(700), 0.0);
  Spectrum too_bright = flat;
  too_bright.values[3] = 1.2;
  EXPECT_EQ(device_->setSpectrum(too_bright).code(), absl::StatusCode::kOutOfRange);
}

TEST_F(SimLightSourceTest, TheCcdSeesTheOl490BandWithoutAFilter) {
  SimFrameCamera ccd(SimFrameCameraConfig{}, world_, clock_);
  ASSERT_TRUE(ccd.open().ok());
  ASSERT_TRUE(device_->setBand(640, 2).ok());
  ASSERT_TRUE(device_->setOutput(true).ok());
  ASSERT_TRUE(device_->waitSettled(1s).ok());
  auto f = ccd.snap(2s);
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(simulation::SyntheticRenderer::markerWavelengthNm(f->pixels), 640, 2 * 400.0 / 1344);
}

TEST(SimLampTest, BroadbandOnlyAndWarmsUp) {
  VirtualClock clock;
  simulation::SimWorld world(std::make_unique<simulation::SyntheticRenderer>(), clock, 1);
  SimLamp lamp(SimLampConfig{}, world, clock);
  ASSERT_TRUE(lamp.open().ok());
  EXPECT_FALSE(lamp.range().tunable);
  Status st = lamp.setBand(560, 10);
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(st), HasSubstr("lamp (sim)"));
  ASSERT_TRUE(lamp.setOutput(true).ok());
  const auto t0 = clock.now();
  ASSERT_TRUE(lamp.waitSettled(2s).ok());
  EXPECT_EQ(clock.now() - t0, 300ms);
  // A 3200 K lamp rises towards the red over the visible range.
  EXPECT_GT(world.opticalPath().illumination.at(700), world.opticalPath().illumination.at(500));
  EXPECT_NEAR(SimLamp::planckSpectrum(3200).at(780), 1.0, 1e-12);
  lamp.close();
  EXPECT_TRUE(world.opticalPath().illumination.empty());  // closing leaves the light off
}

}  // namespace
}  // namespace mvhsi::drivers
