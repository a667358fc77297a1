// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/sim_frame_camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "drivers/light_source/sim_lamp.h"
#include "drivers/trigger/sim_trigger.h"
#include "drivers/tunable_filter/sim_tunable_filter.h"
#include "tests/drivers/sim_fixture.h"

namespace mvhsi::drivers {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;
constexpr double kMarkerTolNm = 2 * 400.0 / 1344;  // see synthetic_renderer_test.cpp

class SimFrameCameraTest : public testing::SimFixture {
 protected:
  void SetUp() override {
    SimFrameCameraConfig c;
    c.readout_ms = 110;
    camera_ = std::make_unique<SimFrameCamera>(c, world_, clock_);
    filter_ = std::make_unique<SimTunableFilter>(SimTunableFilterConfig{}, world_, clock_);
    lamp_ = std::make_unique<SimLamp>(SimLampConfig{}, world_, clock_);
    ASSERT_TRUE(camera_->open().ok());
    ASSERT_TRUE(filter_->open().ok());
    ASSERT_TRUE(lamp_->open().ok());
    ASSERT_TRUE(lamp_->setOutput(true).ok());
    ASSERT_TRUE(lamp_->waitSettled(1s).ok());
  }
  StatusOr<Frame> snapAt(double nm, double exposure_s) {
    EXPECT_TRUE(filter_->setWavelength(nm).ok());
    EXPECT_TRUE(filter_->waitSettled(1s).ok());
    FrameSettings s = camera_->settings();
    s.exposure_s = exposure_s;
    EXPECT_TRUE(camera_->configure(s).ok());
    return camera_->snap(5s);
  }
  std::unique_ptr<SimFrameCamera> camera_;
  std::unique_ptr<SimTunableFilter> filter_;
  std::unique_ptr<SimLamp> lamp_;
};

TEST_F(SimFrameCameraTest, SnapTakesExposurePlusReadoutAndShowsTheTunedBand) {
  ASSERT_TRUE(filter_->setWavelength(540).ok());
  ASSERT_TRUE(filter_->waitSettled(1s).ok());
  FrameSettings s = camera_->settings();
  s.exposure_s = 0.2;
  ASSERT_TRUE(camera_->configure(s).ok());
  const auto t0 = clock_.now();
  auto frame = camera_->snap(5s);
  ASSERT_TRUE(frame.ok()) << frame.status();
  // 200 ms exposure + 110 ms full-frame readout, exactly: the clock is virtual.
  EXPECT_EQ(clock_.now() - t0, 310ms);
  EXPECT_EQ(frame->pixels.size(), cv::Size(1344, 1024));
  EXPECT_EQ(frame->bit_depth, 12);
  EXPECT_DOUBLE_EQ(frame->exposure_s, 0.2);
  EXPECT_DOUBLE_EQ(frame->sensor_temperature_c, -30.0);
  EXPECT_NEAR(simulation::SyntheticRenderer::markerWavelengthNm(frame->pixels), 540, kMarkerTolNm);
  double max_dn;
  cv::minMaxLoc(frame->pixels, nullptr, &max_dn);
  EXPECT_LT(max_dn, 4096);  // 12 significant bits
}

TEST_F(SimFrameCameraTest, ExposingBeforeTheFilterSettledRecordsThePreviousBand) {
  ASSERT_TRUE(snapAt(600, 0.1).ok());
  ASSERT_TRUE(filter_->setWavelength(520).ok());  // no waitSettled: 50 ms settle still running
  auto early = camera_->snap(5s);
  ASSERT_TRUE(early.ok());
  EXPECT_NEAR(simulation::SyntheticRenderer::markerWavelengthNm(early->pixels), 600, kMarkerTolNm);
}

TEST_F(SimFrameCameraTest, SignalScalesWithExposureAndGain) {
  auto a = snapAt(560, 0.1);
  auto b = snapAt(560, 0.3);
  ASSERT_TRUE(a.ok() && b.ok());
  const double off = simulation::SyntheticRenderer::kOffsetDn12;
  // Mean over 1.4 Mpx, dark current differs by 0.8 DN of ~1000 DN: 1 % tolerance.
  EXPECT_NEAR((cv::mean(b->pixels)[0] - off) / (cv::mean(a->pixels)[0] - off), 3.0, 0.03);
  FrameSettings s = camera_->settings();
  s.exposure_s = 0.1;
  s.gain = 2.0;
  ASSERT_TRUE(camera_->configure(s).ok());
  auto g = camera_->snap(5s);
  ASSERT_TRUE(g.ok());
  EXPECT_NEAR((cv::mean(g->pixels)[0] - off) / (cv::mean(a->pixels)[0] - off), 2.0, 0.02);
}

TEST_F(SimFrameCameraTest, RejectsUnsupportedSettingsWithTheReason) {
  FrameSettings s = camera_->settings();
  s.binning = 3;
  auto r = camera_->configure(s);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(r.status()), HasSubstr("ccd (sim): binning 3"));
  s = camera_->settings();
  s.exposure_s = 20;
  EXPECT_EQ(camera_->configure(s).status().code(), absl::StatusCode::kOutOfRange);
  s = camera_->settings();
  s.bit_depth = 16;  // 12-bit sensor
  EXPECT_EQ(camera_->configure(s).status().code(), absl::StatusCode::kOutOfRange);
  s = camera_->settings();
  s.roi = cv::Rect(1300, 0, 100, 100);
  EXPECT_EQ(camera_->configure(s).status().code(), absl::StatusCode::kOutOfRange);
  ASSERT_TRUE(camera_->startAcquisition().ok());
  EXPECT_EQ(camera_->configure(camera_->settings()).status().code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(camera_->stopAcquisition().ok());
}

TEST_F(SimFrameCameraTest, BinnedRoiFrameHasTheBinnedSizeAndShorterReadout) {
  FrameSettings s = camera_->settings();
  s.exposure_s = 0.05;
  s.binning = 2;
  s.roi = cv::Rect(0, 0, 1344, 512);
  ASSERT_TRUE(camera_->configure(s).ok());
  const auto t0 = clock_.now();
  auto f = camera_->snap(5s);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->pixels.size(), cv::Size(672, 256));
  // Readout scales with rows shifted: 512 rows of 1024, two at a time → 110 ms / 4.
  EXPECT_EQ(clock_.now() - t0, 50ms + 27500us);
}

TEST_F(SimFrameCameraTest, InjectedTimeoutWaitsTheTimeoutThenFails) {
  ASSERT_TRUE(camera_->properties().set("sim_fault", std::string("timeout")).ok());
  const auto t0 = clock_.now();
  auto f = camera_->snap(2s);
  EXPECT_EQ(f.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(clock_.now() - t0, 2s);
  EXPECT_TRUE(camera_->snap(2s).ok());  // one-shot: the next frame arrives
}

TEST_F(SimFrameCameraTest, InjectedDisconnectAfterTwoFramesKeepsTheDeviceGoneUntilReopened) {
  ASSERT_TRUE(camera_->properties().set("sim_fault_after", int64_t{2}).ok());
  ASSERT_TRUE(camera_->properties().set("sim_fault", std::string("disconnect")).ok());
  EXPECT_TRUE(camera_->snap(2s).ok());
  EXPECT_TRUE(camera_->snap(2s).ok());
  auto f = camera_->snap(2s);
  EXPECT_EQ(f.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(messageOf(f.status()), HasSubstr("vanished"));
  EXPECT_EQ(camera_->state(), DeviceState::Disconnected);
  EXPECT_EQ(camera_->snap(2s).status().code(), absl::StatusCode::kUnavailable);
  ASSERT_TRUE(camera_->open().ok());  // replugged
  EXPECT_TRUE(camera_->snap(2s).ok());
}

TEST_F(SimFrameCameraTest, InjectedBadFrameIsDataLoss) {
  ASSERT_TRUE(camera_->properties().set("sim_fault", std::string("bad_frame")).ok());
  EXPECT_EQ(camera_->snap(2s).status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(camera_->state(), DeviceState::Ready);  // a bad transfer leaves the camera usable
}

TEST_F(SimFrameCameraTest, CancelAbortsAnExposure) {
  std::stop_source stop;
  stop.request_stop();
  auto f = camera_->snap(2s, stop.get_token());
  EXPECT_EQ(f.status().code(), absl::StatusCode::kAborted);
  EXPECT_EQ(camera_->state(), DeviceState::Ready);
}

TEST_F(SimFrameCameraTest, FreeRunFramesFollowAtTheFrameRate) {
  FrameSettings s = camera_->settings();
  s.exposure_s = 0.05;  // shorter than the 110 ms readout: readout limits the rate
  s.trigger = TriggerMode::FreeRun;
  ASSERT_TRUE(camera_->configure(s).ok());
  ASSERT_TRUE(camera_->startAcquisition().ok());
  auto f0 = camera_->waitFrame(1s);
  auto f1 = camera_->waitFrame(1s);
  ASSERT_TRUE(f0.ok() && f1.ok());
  EXPECT_EQ(f1->index, f0->index + 1);
  EXPECT_EQ(f1->timestamp - f0->timestamp, 110ms);
  EXPECT_EQ(camera_->trigger().code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(camera_->stopAcquisition().ok());
}

TEST_F(SimFrameCameraTest, HardwareTriggerStartsTheExposureAtTheEdge) {
  SimTrigger trigger(SimTriggerConfig{}, world_, clock_);
  ASSERT_TRUE(trigger.open().ok());
  FrameSettings s = camera_->settings();
  s.exposure_s = 0.1;
  s.trigger = TriggerMode::Hardware;
  ASSERT_TRUE(camera_->configure(s).ok());
  ASSERT_TRUE(camera_->startAcquisition().ok());
  EXPECT_EQ(camera_->waitFrame(50ms).status().code(), absl::StatusCode::kDeadlineExceeded);  // no edge yet
  const auto wall_edge = clock_.wallNow();
  ASSERT_TRUE(trigger.pulse("ccd_trigger", 1ms).ok());
  auto f = camera_->waitFrame(1s);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->timestamp, wall_edge);
  // The camera's exposure-active output reaches the trigger's input line.
  auto edge = trigger.waitEdge("ccd_exposure_active", 10ms);
  ASSERT_TRUE(edge.ok());
  EXPECT_TRUE(edge->has_value());
  ASSERT_TRUE(camera_->stopAcquisition().ok());
}

TEST_F(SimFrameCameraTest, PropertiesConfigureTheCamera) {
  ASSERT_TRUE(camera_->properties().set("exposure_s", 0.5).ok());
  EXPECT_DOUBLE_EQ(camera_->settings().exposure_s, 0.5);
  EXPECT_EQ(camera_->properties().set("binning", int64_t{3}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::get<int64_t>(*camera_->properties().get("sensor_width")), 1344);
}

TEST_F(SimFrameCameraTest, ClosedCameraRefusesWithAClearMessage) {
  camera_->close();
  auto f = camera_->snap(1s);
  EXPECT_EQ(f.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(f.status()), HasSubstr("ccd (sim): device is closed"));
}

TEST_F(SimFrameCameraTest, ZeroLatencyTakesNoTime) {
  SimFrameCameraConfig c;
  c.zero_latency = true;
  SimFrameCamera fast(c, world_, clock_);
  ASSERT_TRUE(fast.open().ok());
  const auto t0 = clock_.now();
  ASSERT_TRUE(fast.snap(1s).ok());
  EXPECT_EQ(clock_.now(), t0);
}

TEST_F(SimFrameCameraTest, ExposureEndComesBeforeTheReadoutAndTheNextBandDoesNotReachTheFrame) {
  ASSERT_TRUE(filter_->setWavelength(540).ok());
  ASSERT_TRUE(filter_->waitSettled(1s).ok());
  FrameSettings s = camera_->settings();
  s.exposure_s = 0.2;
  ASSERT_TRUE(camera_->configure(s).ok());
  EXPECT_TRUE(camera_->capabilities().exposure_end);
  ASSERT_TRUE(camera_->startAcquisition(1).ok());
  EXPECT_EQ(camera_->waitExposureEnd(1s).code(), absl::StatusCode::kFailedPrecondition);  // nothing triggered
  const auto t0 = clock_.now();
  ASSERT_TRUE(camera_->trigger().ok());
  ASSERT_TRUE(camera_->waitExposureEnd(1s).ok());
  EXPECT_EQ(clock_.now() - t0, 200ms);
  ASSERT_TRUE(filter_->setWavelength(620).ok());  // retuned during the read-out
  auto f = camera_->waitFrame(1s);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(clock_.now() - t0, 310ms);
  EXPECT_NEAR(simulation::SyntheticRenderer::markerWavelengthNm(f->pixels), 540, kMarkerTolNm);
  EXPECT_EQ(f->timestamp_source, TimestampSource::Device);
  EXPECT_EQ(f->stream.completed_frames, 1u);
  ASSERT_TRUE(camera_->stopAcquisition().ok());
}

TEST_F(SimFrameCameraTest, CapabilitiesMatchWhatConfigureAccepts) {
  const FrameCameraCapabilities c = camera_->capabilities();
  EXPECT_EQ(c.bit_depths, (std::vector<int>{12}));  // a 12-bit sensor
  EXPECT_EQ(c.binning, (std::vector<int>{1, 2, 4, 8}));
  ASSERT_EQ(c.trigger_lines.size(), 1u);
  FrameSettings s = camera_->settings();
  s.trigger = TriggerMode::Hardware;
  s.trigger_line = c.trigger_lines[0];
  s.trigger_delay_s = 0.01;
  EXPECT_TRUE(camera_->configure(s).ok());
  s.trigger_activation = TriggerActivation::FallingEdge;
  EXPECT_EQ(camera_->configure(s).status().code(), absl::StatusCode::kInvalidArgument);
  s.trigger_activation = TriggerActivation::RisingEdge;
  s.trigger_line = "Line7";
  EXPECT_THAT(messageOf(camera_->configure(s).status()), HasSubstr("no trigger input 'Line7'"));
}

TEST_F(SimFrameCameraTest, HardwareTriggerDelayShiftsTheExposure) {
  SimTrigger trigger(SimTriggerConfig{}, world_, clock_);
  ASSERT_TRUE(trigger.open().ok());
  FrameSettings s = camera_->settings();
  s.exposure_s = 0.1;
  s.trigger = TriggerMode::Hardware;
  s.trigger_delay_s = 0.02;
  ASSERT_TRUE(camera_->configure(s).ok());
  ASSERT_TRUE(camera_->startAcquisition().ok());
  const auto wall_edge = clock_.wallNow();
  ASSERT_TRUE(trigger.pulse("ccd_trigger", 1ms).ok());
  auto f = camera_->waitFrame(1s);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->timestamp - wall_edge, 20ms);
  ASSERT_TRUE(camera_->stopAcquisition().ok());
}

TEST_F(SimFrameCameraTest, FreeRunOverflowCountsLostFrames) {
  FrameSettings s = camera_->settings();
  s.exposure_s = 0.05;
  s.trigger = TriggerMode::FreeRun;
  ASSERT_TRUE(camera_->configure(s).ok());
  ASSERT_TRUE(camera_->startAcquisition(2).ok());
  // The client falls behind: in 1 s frames 0–7 are read out (every 110 ms after the first 160 ms), the two
  // buffers hold 6 and 7, frames 0–5 are lost.
  clock_.advance(1s);
  auto f = camera_->waitFrame(1s);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->index, 6u);
  EXPECT_EQ(f->stream.lost_frames, 6u);
  ASSERT_TRUE(camera_->stopAcquisition().ok());
}

}  // namespace
}  // namespace mvhsi::drivers
