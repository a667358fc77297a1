// SPDX-License-Identifier: Apache-2.0
// The V4L2 backend through the fake node (drivers/transport/v4l2_device_fake.h) on a VirtualClock: format
// negotiation, absolute exposure, mmap streaming with the driver's sequence as Frame.index, and the faults a
// UVC node shows (stalls, dropped and damaged frames, the node vanishing and coming back).
#include "drivers/frame_camera/v4l2_frame_camera.h"

#include <gtest/gtest.h>

#include "drivers/transport/v4l2_device_fake.h"

namespace mvhsi::drivers {
namespace {

using Code = absl::StatusCode;
using transport::FakeV4l2Camera;
using transport::FakeV4l2Config;
using transport::fakeV4l2Pixel;
using namespace std::chrono_literals;

class V4l2CameraTest : public ::testing::Test {
 protected:
  explicit V4l2CameraTest(FakeV4l2Config node = {}) : node_config(std::move(node)) {}

  std::unique_ptr<V4l2FrameCamera> make(const std::function<void(V4l2FrameCameraConfig&)>& edit = {}) {
    V4l2FrameCameraConfig c;
    c.path = node_config.path;
    c.opener = node.opener();
    c.initial.exposure_s = 0.01;
    if (edit) edit(c);
    return std::make_unique<V4l2FrameCamera>(std::move(c), clock);
  }

  FakeV4l2Config node_config;
  VirtualClock clock;
  FakeV4l2Camera node{node_config, clock};
};

TEST_F(V4l2CameraTest, OpenNegotiatesY16AndManualAbsoluteExposure) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(cam->sensorSize(), cv::Size(1280, 1024));
  EXPECT_EQ(node.format().fourcc, uint32_t(V4L2_PIX_FMT_Y16));
  EXPECT_EQ(node.control(V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(node.control(V4L2_CID_EXPOSURE_ABSOLUTE), 100);  // 10 ms in 100 µs units
  EXPECT_DOUBLE_EQ(cam->settings().exposure_s, 0.01);
  EXPECT_EQ(cam->settings().bit_depth, 16);
  EXPECT_EQ(std::get<std::string>(*cam->properties().get("pixel_format")), "Y16 ");
}

TEST_F(V4l2CameraTest, EightBitsUsesGreyAndExposureSnapsToTheUnit) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  FrameSettings s = cam->settings();
  s.bit_depth = 8;
  s.exposure_s = 0.01234;
  auto applied = cam->configure(s);
  ASSERT_TRUE(applied.ok()) << applied.status();
  EXPECT_EQ(node.format().fourcc, uint32_t(V4L2_PIX_FMT_GREY));
  EXPECT_DOUBLE_EQ(applied->exposure_s, 0.0123);
  EXPECT_EQ(applied->bit_depth, 8);
}

TEST_F(V4l2CameraTest, AMissingDepthNamesTheFormatsOffered) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  FrameSettings s = cam->settings();
  s.bit_depth = 12;
  auto st = cam->configure(s).status();
  EXPECT_EQ(st.code(), Code::kOutOfRange);
  EXPECT_NE(messageOf(st).find("GREY"), std::string::npos) << st;
  EXPECT_EQ(messageOf(st).rfind("ccd (v4l2): ", 0), 0u) << st;
}

TEST_F(V4l2CameraTest, ThereIsNoSoftwareTrigger) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  FrameSettings s = cam->settings();
  s.trigger = TriggerMode::Software;
  auto st = cam->configure(s).status();
  EXPECT_EQ(st.code(), Code::kOutOfRange);
  EXPECT_NE(messageOf(st).find("no software trigger"), std::string::npos) << st;
  EXPECT_EQ(cam->properties().find("trigger_mode")->allowed_values, std::vector<std::string>{"free_run"});
  auto snapped = cam->snap(1s);  // one frame of the free-running stream instead
  ASSERT_TRUE(snapped.ok()) << snapped.status();
  EXPECT_EQ(snapped->pixels.size(), cv::Size(1280, 1024));
  EXPECT_EQ(cam->settings().trigger, TriggerMode::FreeRun);
  ASSERT_TRUE(cam->startAcquisition().ok());
  EXPECT_EQ(cam->trigger().code(), Code::kFailedPrecondition);
}

TEST_F(V4l2CameraTest, BinningAndOutOfRangeExposureAreRefused) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  FrameSettings s = cam->settings();
  s.binning = 2;
  EXPECT_EQ(cam->configure(s).status().code(), Code::kOutOfRange);
  s.binning = 1;
  s.exposure_s = 20;  // the fake's maximum is 10 s
  EXPECT_EQ(cam->configure(s).status().code(), Code::kOutOfRange);
}

TEST_F(V4l2CameraTest, StreamsFramesWithTheDriverSequenceAsIndex) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  ASSERT_TRUE(cam->startAcquisition(3).ok());
  EXPECT_EQ(cam->state(), DeviceState::Busy);
  EXPECT_EQ(node.queuedBuffers(), 4);  // the config's minimum wins over the request
  for (uint64_t i = 0; i < 3; ++i) {
    auto f = cam->waitFrame(1s);
    ASSERT_TRUE(f.ok()) << f.status();
    EXPECT_EQ(f->index, i);
    EXPECT_EQ(f->pixels.size(), cv::Size(1280, 1024));
    EXPECT_EQ(f->pixels.type(), CV_16UC1);
    EXPECT_EQ(f->pixels.at<uint16_t>(7, 9), fakeV4l2Pixel(V4L2_PIX_FMT_Y16, 9, 7, uint32_t(i)));
    EXPECT_EQ(f->bit_depth, 16);
  }
  node.dropFrames(2);
  auto f = cam->waitFrame(1s);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->index, 5u);  // a gap: two frames lost
  EXPECT_EQ(std::get<double>(*cam->properties().get("frames_dropped")), 2.0);
  EXPECT_EQ(f->stream.completed_frames, 4u);
  EXPECT_EQ(f->stream.lost_frames, 2u);
  EXPECT_EQ(f->timestamp_source, TimestampSource::Host);
  EXPECT_EQ(cam->transportStatistics().at("frames"), 4);
  ASSERT_TRUE(cam->stopAcquisition().ok());
  EXPECT_FALSE(node.streaming());
  EXPECT_EQ(cam->state(), DeviceState::Ready);
}

TEST_F(V4l2CameraTest, TimestampIsTheStartOfTheExposure) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  ASSERT_TRUE(cam->startAcquisition().ok());
  const Clock::WallTime start = clock.wallNow();
  auto f = cam->waitFrame(1s);
  ASSERT_TRUE(f.ok());
  // The fake stamps the end of the frame period (33 ms after STREAMON); the exposure began 10 ms before.
  EXPECT_EQ(f->timestamp - start, std::chrono::milliseconds(23));
}

TEST_F(V4l2CameraTest, RoiIsCutOnTheHost) {
  auto cam = make([](V4l2FrameCameraConfig& c) { c.initial.roi = cv::Rect(100, 20, 64, 48); });
  ASSERT_TRUE(cam->open().ok());
  ASSERT_TRUE(cam->startAcquisition().ok());
  auto f = cam->waitFrame(1s);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->pixels.size(), cv::Size(64, 48));
  EXPECT_EQ(f->pixels.at<uint16_t>(0, 0), fakeV4l2Pixel(V4L2_PIX_FMT_Y16, 100, 20, 0));
}

TEST_F(V4l2CameraTest, DamagedFrameIsDataLossAndTheStreamGoesOn) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  ASSERT_TRUE(cam->startAcquisition().ok());
  node.damageNextFrame();
  EXPECT_EQ(cam->waitFrame(1s).status().code(), Code::kDataLoss);
  auto f = cam->waitFrame(1s);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->index, 1u);
  EXPECT_EQ(f->stream.failed_frames, 1u);  // the damaged one, as the next frame tells
  EXPECT_EQ(f->stream.completed_frames, 1u);
  EXPECT_EQ(cam->transportStatistics().at("damaged_frames"), 1);
}

TEST_F(V4l2CameraTest, CapabilitiesAreFreeRunAndWhatTheNodeOffers) {
  auto cam = make();
  FrameCameraCapabilities before = cam->capabilities();  // before open(): the configured depth
  EXPECT_EQ(before.trigger_modes, std::vector<TriggerMode>{TriggerMode::FreeRun});
  EXPECT_EQ(before.bit_depths, std::vector<int>{16});
  ASSERT_TRUE(cam->open().ok());
  FrameCameraCapabilities c = cam->capabilities();
  EXPECT_EQ(c.trigger_modes, std::vector<TriggerMode>{TriggerMode::FreeRun});
  EXPECT_EQ(c.binning, std::vector<int>{1});
  EXPECT_EQ(c.bit_depths, (std::vector<int>{8, 16}));  // GREY / YUYV and Y16
  EXPECT_GT(c.max_exposure_s, c.min_exposure_s);
  EXPECT_FALSE(c.exposure_end);
  EXPECT_EQ(cam->waitExposureEnd(1s).code(), Code::kUnimplemented);
}

TEST_F(V4l2CameraTest, StalledCameraTimesOutAfterTheTimeout) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  ASSERT_TRUE(cam->startAcquisition().ok());
  node.stallFrames(100);
  const auto t0 = clock.now();
  auto st = cam->waitFrame(300ms).status();
  EXPECT_EQ(st.code(), Code::kDeadlineExceeded) << st;
  EXPECT_EQ(clock.now() - t0, 300ms);
  EXPECT_EQ(cam->state(), DeviceState::Busy);  // a stall is not a disconnect
}

TEST_F(V4l2CameraTest, CancelStopsTheWait) {
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  ASSERT_TRUE(cam->startAcquisition().ok());
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(cam->waitFrame(1s, stop.get_token()).status().code(), Code::kAborted);
}

TEST_F(V4l2CameraTest, VanishedNodeIsUnavailableAtOnceUntilReopened) {
  std::vector<StateChange> changes;  // outlives the camera, whose close() still reports
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  ASSERT_TRUE(cam->startAcquisition().ok());
  ASSERT_TRUE(cam->waitFrame(1s).ok());
  cam->setStateObserver([&](const DeviceInfo&, const StateChange& c) { changes.push_back(c); });
  node.vanish();
  auto st = cam->waitFrame(1s).status();
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_EQ(cam->state(), DeviceState::Disconnected);
  ASSERT_FALSE(changes.empty());
  EXPECT_EQ(changes.back().to, DeviceState::Disconnected);
  EXPECT_EQ(changes.back().reason, "the video node vanished");
  const auto t0 = clock.now();
  EXPECT_EQ(cam->waitFrame(1s).status().code(), Code::kUnavailable);
  EXPECT_EQ(cam->configure(cam->settings()).status().code(), Code::kUnavailable);
  EXPECT_EQ(clock.now(), t0);                      // no waiting on a device that is gone
  EXPECT_EQ(cam->open().code(), Code::kNotFound);  // still unplugged
  node.reappear();
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(node.control(V4L2_CID_EXPOSURE_ABSOLUTE), 100);  // the settings are written again
  ASSERT_TRUE(cam->startAcquisition().ok());
  auto f = cam->waitFrame(1s);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->index, 0u);
}

TEST_F(V4l2CameraTest, BusyNodeNamesTheConfigKey) {
  node.setBusy(true);
  auto cam = make([](V4l2FrameCameraConfig& c) { c.path_key = "rig.yaml:7: devices.ccd.camera"; });
  auto st = cam->open();
  EXPECT_EQ(st.code(), Code::kUnavailable);
  EXPECT_NE(messageOf(st).find("another application"), std::string::npos) << st;
  EXPECT_NE(messageOf(st).find("rig.yaml:7: devices.ccd.camera"), std::string::npos) << st;
  EXPECT_EQ(cam->state(), DeviceState::Closed);
}

TEST_F(V4l2CameraTest, GainMapsOntoTheRawControl) {
  auto cam = make([](V4l2FrameCameraConfig& c) { c.gain_raw_per_unit = 10; });
  ASSERT_TRUE(cam->open().ok());
  FrameSettings s = cam->settings();
  s.gain = 3.5;
  ASSERT_TRUE(cam->configure(s).ok());
  EXPECT_EQ(node.control(V4L2_CID_GAIN), 25);
  s.gain = 12;  // 1 + 100 / 10 = 11 at most
  EXPECT_EQ(cam->configure(s).status().code(), Code::kOutOfRange);
}

TEST_F(V4l2CameraTest, PropertiesReadTheCacheAndSetThroughConfigure) {
  auto cam = make();
  EXPECT_EQ(std::get<double>(*cam->properties().get("exposure_s")), 0.01);  // before open: the config's
  ASSERT_TRUE(cam->properties().set("exposure_s", 0.05).ok());              // remembered for open()
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(node.control(V4L2_CID_EXPOSURE_ABSOLUTE), 500);
  ASSERT_TRUE(cam->properties().set("exposure_s", 0.02).ok());
  EXPECT_EQ(node.control(V4L2_CID_EXPOSURE_ABSOLUTE), 200);
  EXPECT_EQ(cam->properties().set("trigger_mode", std::string("software")).code(), Code::kInvalidArgument);
}

class V4l2YuyvOnlyTest : public V4l2CameraTest {
 protected:
  V4l2YuyvOnlyTest()
      : V4l2CameraTest([] {
          FakeV4l2Config c;
          c.formats = {V4L2_PIX_FMT_YUYV};
          c.has_gain = false;
          return c;
        }()) {}
};

TEST_F(V4l2YuyvOnlyTest, EightBitsFromTheLumaOfYuyv) {
  auto cam = make([](V4l2FrameCameraConfig& c) { c.initial.bit_depth = 8; });
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(node.format().fourcc, uint32_t(V4L2_PIX_FMT_YUYV));
  ASSERT_TRUE(cam->startAcquisition().ok());
  auto f = cam->waitFrame(1s);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->pixels.at<uint16_t>(3, 250), fakeV4l2Pixel(V4L2_PIX_FMT_YUYV, 250, 3, 0));
  EXPECT_EQ(f->bit_depth, 8);
}

TEST_F(V4l2YuyvOnlyTest, SixteenBitsIsRefusedAtOpenAndGainMustBeUnity) {
  auto cam = make();  // bit depth 16 by default
  EXPECT_EQ(cam->open().code(), Code::kOutOfRange);
  auto cam8 = make([](V4l2FrameCameraConfig& c) {
    c.initial.bit_depth = 8;
    c.initial.gain = 2;
  });
  auto st = cam8->open();
  EXPECT_EQ(st.code(), Code::kOutOfRange);
  EXPECT_NE(messageOf(st).find("no gain control"), std::string::npos) << st;
}

class V4l2NoExposureTest : public V4l2CameraTest {
 protected:
  V4l2NoExposureTest()
      : V4l2CameraTest([] {
          FakeV4l2Config c;
          c.has_exposure = false;
          return c;
        }()) {}
};

TEST_F(V4l2NoExposureTest, ANodeWithoutAbsoluteExposureIsRefused) {
  auto st = make()->open();
  EXPECT_EQ(st.code(), Code::kFailedPrecondition);
  EXPECT_NE(messageOf(st).find("V4L2_CID_EXPOSURE_ABSOLUTE"), std::string::npos) << st;
}

// The kernel path as far as this machine allows: no video nodes here.
TEST(V4l2LinuxDevice, MissingNodeIsNotFoundAndAFileIsNotAVideoNode) {
  VirtualClock clock;
  V4l2FrameCameraConfig c;
  c.path = "/dev/video-mvhsi-test-absent";
  V4l2FrameCamera absent(c, clock);
  auto st = absent.open();
  EXPECT_EQ(st.code(), Code::kNotFound);
  EXPECT_NE(messageOf(st).find("v4l2-ctl --list-devices"), std::string::npos) << st;
  c.path = "/dev/null";  // a character device without V4L2 ioctls
  V4l2FrameCamera null_node(c, clock);
  EXPECT_EQ(null_node.open().code(), Code::kUnimplemented);
  c.path = std::string(MVHSI_TEST_SOURCE_DIR) + "/CMakeLists.txt";
  V4l2FrameCamera file(c, clock);
  EXPECT_EQ(file.open().code(), Code::kInvalidArgument);
}

}  // namespace
}  // namespace mvhsi::drivers
