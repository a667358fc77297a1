// SPDX-License-Identifier: Apache-2.0
// The Aravis backend on Aravis' in-process Fake camera ("Fake_1"), configuration and free-run streaming only
// (it ignores the software trigger). Trigger, packet loss, reconnect and a second controller are tested
// against arv-fake-gv-camera-0.8 (aravis_gv_integration_test.cpp).
#include <gtest/gtest.h>

#include "drivers/frame_camera/aravis_frame_camera.h"

namespace mvhsi::drivers {
namespace {

using Code = absl::StatusCode;
using namespace std::chrono_literals;

AravisFrameCameraConfig fakeConfig() {
  AravisFrameCameraConfig c;
  c.connect = {.camera = "Fake_1", .enable_fake_interface = true};
  c.initial.exposure_s = 0.01;
  c.initial.bit_depth = 16;
  c.initial.trigger = TriggerMode::FreeRun;
  c.initial.roi = cv::Rect(0, 0, 256, 128);
  c.settings.frame_rate_hz = 100;
  return c;
}

TEST(AravisFakeCamera, OpenReadsTheCameraAndAppliesTheSettings) {
  SteadyClock clock;
  AravisFrameCamera cam(fakeConfig(), clock);
  EXPECT_EQ(cam.sensorSize(), cv::Size());  // nothing known before open()
  ASSERT_TRUE(cam.open().ok());
  EXPECT_EQ(cam.state(), DeviceState::Ready);
  EXPECT_EQ(cam.sensorSize(), cv::Size(2048, 2048));
  EXPECT_EQ(cam.settings().roi, cv::Rect(0, 0, 256, 128));
  EXPECT_EQ(std::get<std::string>(*cam.properties().get("camera_vendor")), "Aravis");
  EXPECT_EQ(std::get<std::string>(*cam.properties().get("transport")), "Aravis Fake");
  EXPECT_DOUBLE_EQ(std::get<double>(*cam.properties().get("max_exposure_s")), 10.0);
}

TEST(AravisFakeCamera, CapabilitiesComeFromTheCameraOnceOpen) {
  SteadyClock clock;
  AravisFrameCamera cam(fakeConfig(), clock);
  EXPECT_EQ(cam.capabilities().bit_depths, std::vector<int>{16});  // the configured one until open()
  ASSERT_TRUE(cam.open().ok());
  const FrameCameraCapabilities c = cam.capabilities();
  EXPECT_EQ(c.trigger_modes,
            (std::vector<TriggerMode>{TriggerMode::Software, TriggerMode::Hardware, TriggerMode::FreeRun}));
  EXPECT_EQ(c.trigger_lines, std::vector<std::string>{"Line0"});
  EXPECT_EQ(c.trigger_activations, std::vector<TriggerActivation>{TriggerActivation::RisingEdge});
  EXPECT_EQ(c.bit_depths, (std::vector<int>{8, 16}));  // the fake has no Mono12
  EXPECT_EQ(c.pixel_formats, (std::vector<PixelFormat>{PixelFormat::Mono8, PixelFormat::Mono16}));
  EXPECT_DOUBLE_EQ(c.max_exposure_s, 10.0);
  EXPECT_FALSE(c.exposure_end);
  FrameSettings s = cam.settings();
  s.bit_depth = 12;
  EXPECT_EQ(cam.configure(s).status().code(), Code::kOutOfRange);
}

TEST(AravisFakeCamera, FreeRunFramesCarryTheRampAndConsecutiveIndexes) {
  SteadyClock clock;
  AravisFrameCamera cam(fakeConfig(), clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition(4).ok());
  EXPECT_EQ(cam.state(), DeviceState::Busy);
  for (uint64_t i = 0; i < 5; ++i) {
    auto f = cam.waitFrame(2s);
    ASSERT_TRUE(f.ok()) << f.status();
    EXPECT_EQ(f->index, i);
    ASSERT_EQ(f->pixels.size(), cv::Size(256, 128));
    EXPECT_EQ(f->bit_depth, 16);
  }
  // 256 · (x + y + block id) mod 65535: consecutive frames differ by 256 at every pixel.
  auto a = cam.waitFrame(2s);
  auto b = cam.waitFrame(2s);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(b->index, a->index + 1);
  EXPECT_EQ(int(b->pixels.at<uint16_t>(10, 20)) - int(a->pixels.at<uint16_t>(10, 20)), 256);
  EXPECT_GE(b->stream.completed_frames, 7u);  // Aravis' counters as of that frame
  EXPECT_LE(b->stream.completed_frames, cam.streamCounters().completed_buffers);
  EXPECT_EQ(b->timestamp_source, TimestampSource::Host);
  ASSERT_TRUE(cam.stopAcquisition().ok());
  EXPECT_EQ(cam.state(), DeviceState::Ready);
  EXPECT_GE(cam.streamCounters().completed_buffers, 7u);
  EXPECT_GE(cam.transportStatistics().at("frames"), 7);
}

TEST(AravisFakeCamera, SettingsChangeBetweenAcquisitionsNotDuring) {
  SteadyClock clock;
  AravisFrameCamera cam(fakeConfig(), clock);
  ASSERT_TRUE(cam.open().ok());
  FrameSettings s = cam.settings();
  s.bit_depth = 8;
  s.binning = 2;
  s.roi = cv::Rect(64, 32, 128, 64);
  auto applied = cam.configure(s);
  ASSERT_TRUE(applied.ok()) << applied.status();
  EXPECT_EQ(applied->roi, cv::Rect(64, 32, 128, 64));
  ASSERT_TRUE(cam.startAcquisition().ok());
  auto f = cam.waitFrame(2s);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->pixels.size(), cv::Size(64, 32));  // binned pixels
  EXPECT_EQ(f->bit_depth, 8);
  EXPECT_EQ(cam.configure(s).status().code(), Code::kFailedPrecondition);
  ASSERT_TRUE(cam.stopAcquisition().ok());
}

TEST(AravisFakeCamera, Mono12IsRefusedNamingTheFormatsTheCameraHas) {
  SteadyClock clock;
  AravisFrameCameraConfig c = fakeConfig();
  c.initial.bit_depth = 12;
  AravisFrameCamera cam(c, clock);
  auto st = cam.open();
  EXPECT_EQ(st.code(), Code::kOutOfRange);
  EXPECT_NE(messageOf(st).find("Mono16"), std::string::npos) << st;
  EXPECT_EQ(cam.state(), DeviceState::Closed);
}

TEST(AravisFakeCamera, ConfiguredFeaturesAreWrittenAndAnUnknownOneNamesItsKey) {
  SteadyClock clock;
  AravisFrameCameraConfig c = fakeConfig();
  c.features = {{"AcquisitionFrameRate", "40"}};
  AravisFrameCamera good(c, clock);
  ASSERT_TRUE(good.open().ok());
  good.close();
  c.features.emplace_back("NoSuchFeature", "1");
  c.features_key = "aravis-ccd.yaml:30: devices.ccd.features";
  AravisFrameCamera bad(c, clock);
  auto st = bad.open();
  EXPECT_EQ(st.code(), Code::kNotFound);
  EXPECT_NE(messageOf(st).find("aravis-ccd.yaml:30: devices.ccd.features.NoSuchFeature"), std::string::npos)
      << st;
}

TEST(AravisFakeCamera, AnUnknownCameraNamesTheKeyAndTheCamerasSeen) {
  SteadyClock clock;
  AravisFrameCameraConfig c = fakeConfig();
  c.connect.camera = "no-such-camera";
  c.camera_key = "aravis-ccd.yaml:12: devices.ccd.camera";
  AravisFrameCamera cam(c, clock);
  auto st = cam.open();
  EXPECT_EQ(st.code(), Code::kNotFound);
  EXPECT_EQ(messageOf(st).rfind("ccd (aravis): ", 0), 0u) << st;
  EXPECT_NE(messageOf(st).find("Fake_1"), std::string::npos) << st;
  EXPECT_NE(messageOf(st).find("devices.ccd.camera"), std::string::npos) << st;
}

TEST(AravisFakeCamera, WaitFrameCancelsWithinASliceAndNeedsAnAcquisition) {
  SteadyClock clock;
  AravisFrameCamera cam(fakeConfig(), clock);
  ASSERT_TRUE(cam.open().ok());
  EXPECT_EQ(cam.waitFrame(1s).status().code(), Code::kFailedPrecondition);
  ASSERT_TRUE(cam.startAcquisition().ok());
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(cam.waitFrame(10s, stop.get_token()).status().code(), Code::kAborted);
  EXPECT_EQ(cam.trigger().code(), Code::kFailedPrecondition);  // free-run: no software trigger
}

TEST(AravisFakeCamera, PropertiesSetBeforeOpenApplyAtOpen) {
  SteadyClock clock;
  AravisFrameCamera cam(fakeConfig(), clock);
  ASSERT_TRUE(cam.properties().set("exposure_s", 0.02).ok());
  ASSERT_TRUE(cam.properties().set("roi_width", int64_t(512)).ok());
  ASSERT_TRUE(cam.open().ok());
  EXPECT_DOUBLE_EQ(cam.settings().exposure_s, 0.02);
  EXPECT_EQ(cam.settings().roi.width, 512);
  EXPECT_EQ(cam.properties().set("exposure_s", 100.0).code(), Code::kOutOfRange);  // > 10 s
}

TEST(AravisFakeCamera, CloseAndReopen) {
  SteadyClock clock;
  AravisFrameCamera cam(fakeConfig(), clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition().ok());
  cam.close();  // while acquiring
  EXPECT_EQ(cam.state(), DeviceState::Closed);
  EXPECT_EQ(cam.startAcquisition().code(), Code::kFailedPrecondition);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition().ok());
  auto f = cam.waitFrame(2s);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->index, 0u);
}

TEST(AravisFakeCamera, EachAcquisitionCountsFromZeroAndANewSizeGetsANewStream) {
  SteadyClock clock;
  AravisFrameCameraConfig c = fakeConfig();
  c.settings.frame_rate_hz = 5;  // slow enough that no fourth frame completes before the stop
  AravisFrameCamera cam(c, clock);
  ASSERT_TRUE(cam.open().ok());
  for (int round = 0; round < 2; ++round) {  // the second reuses the first's stream
    ASSERT_TRUE(cam.startAcquisition().ok());
    for (uint64_t i = 0; i < 3; ++i) {
      auto f = cam.waitFrame(2s);
      ASSERT_TRUE(f.ok()) << f.status();
      EXPECT_EQ(f->index, i);  // no frame left over from the round before
    }
    ASSERT_TRUE(cam.stopAcquisition().ok());
    EXPECT_GE(cam.streamCounters().completed_buffers, 3u);
    EXPECT_LE(cam.streamCounters().completed_buffers, 5u);  // this round's: both rounds' would be ≥ 6
  }
  FrameSettings s = cam.settings();
  s.roi = cv::Rect(0, 0, 128, 64);
  ASSERT_TRUE(cam.configure(s).ok());
  ASSERT_TRUE(cam.startAcquisition().ok());
  auto f = cam.waitFrame(2s);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->pixels.size(), cv::Size(128, 64));
}

}  // namespace
}  // namespace mvhsi::drivers
