// SPDX-License-Identifier: Apache-2.0
// The Aravis session, settings and stream on Aravis' in-process Fake camera ("Fake_1"): it free-runs and
// ignores the software trigger, so these tests cover configuration and streaming only. Its Mono16 pixels are
// 256 · (x + y + block id) mod 65535 at 10 ms exposure and GainRaw 0 (arvfakecamera.c, diagonal ramp).
#include "drivers/frame_camera/aravis_session.h"

#include <gtest/gtest.h>

#include "drivers/frame_camera/aravis_settings.h"
#include "drivers/frame_camera/aravis_stream.h"

namespace mvhsi::drivers::aravis {
namespace {

using Code = absl::StatusCode;

FrameSettings freeRun(double exposure_s, int bit_depth, cv::Rect roi = {}) {
  FrameSettings s;
  s.exposure_s = exposure_s;
  s.bit_depth = bit_depth;
  s.roi = roi;
  s.trigger = TriggerMode::FreeRun;
  return s;
}

std::unique_ptr<Session> connectFake() {
  auto s = Session::connect({.camera = "Fake_1", .enable_fake_interface = true}, {});
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? std::move(*s) : nullptr;
}

TEST(AravisSession, OpensTheFakeCameraByIdAndBySerial) {
  auto s = connectFake();
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->transport(), Transport::Fake);
  EXPECT_EQ(s->vendor(), "Aravis");
  EXPECT_EQ(s->model(), "Fake");
  s.reset();
  auto by_serial = Session::connect({.camera = "1", .enable_fake_interface = true}, {});
  ASSERT_TRUE(by_serial.ok()) << by_serial.status();
  EXPECT_EQ((*by_serial)->deviceId(), "Fake_1");
}

TEST(AravisSession, AnUnknownCameraIsNotFoundAndListsTheCamerasSeen) {
  auto s = Session::connect({.camera = "no-such-camera", .enable_fake_interface = true}, {});
  ASSERT_EQ(s.status().code(), Code::kNotFound) << s.status();
  EXPECT_NE(messageOf(s.status()).find("Fake_1"), std::string::npos) << s.status();
}

TEST(AravisSession, LimitsComeFromTheGenICamFeatures) {
  auto s = connectFake();
  ASSERT_NE(s, nullptr);
  ASSERT_TRUE(resetCamera(s->features()).ok());
  auto l = readLimits(s->features(), {});
  ASSERT_TRUE(l.ok()) << l.status();
  EXPECT_EQ(l->sensor, cv::Size(2048, 2048));
  EXPECT_EQ(l->exposure_feature, "ExposureTimeAbs");  // the fake has no SFNC ExposureTime
  EXPECT_DOUBLE_EQ(l->min_exposure_s, 10e-6);
  EXPECT_DOUBLE_EQ(l->max_exposure_s, 10.0);
  EXPECT_EQ(l->gain_feature, "GainRaw");
  EXPECT_DOUBLE_EQ(l->max_gain, 11.0);                  // GainRaw 0..10, one raw step per unit
  EXPECT_EQ(l->bit_depths, (std::vector<int>{8, 16}));  // no Mono12 on the fake
  EXPECT_TRUE(l->software_trigger);  // declared in its XML, though the in-process fake ignores it
}

TEST(AravisSession, SettingsAreWrittenAndReadBack) {
  auto s = connectFake();
  ASSERT_NE(s, nullptr);
  Features& f = s->features();
  ASSERT_TRUE(resetCamera(f).ok());
  auto l = readLimits(f, {});
  ASSERT_TRUE(l.ok());
  FrameSettings want = freeRun(0.02, 16, cv::Rect(100, 50, 640, 480));
  want.gain = 3;
  want.binning = 2;
  auto got = applySettings(f, *l, {}, want);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_DOUBLE_EQ(got->exposure_s, 0.02);
  EXPECT_DOUBLE_EQ(got->gain, 3.0);
  EXPECT_EQ(got->binning, 2);
  EXPECT_EQ(got->roi, cv::Rect(100, 50, 640, 480));
  EXPECT_EQ(*f.getInt("Width"), 320);  // binned pixels
  EXPECT_EQ(*f.getInt("OffsetX"), 50);
  EXPECT_EQ(*f.getInt("GainRaw"), 2);
  EXPECT_EQ(*f.getEnum("PixelFormat"), "Mono16");
  EXPECT_EQ(*f.getEnum("TriggerMode"), "Off");
}

TEST(AravisSession, BadSettingsAreRefusedBeforeAnythingIsWritten) {
  auto s = connectFake();
  ASSERT_NE(s, nullptr);
  auto l = readLimits(s->features(), {});
  ASSERT_TRUE(l.ok());
  const FrameSettings base = freeRun(0.01, 16);
  FrameSettings e = base;
  e.exposure_s = 20;
  EXPECT_EQ(applySettings(s->features(), *l, {}, e).status().code(), Code::kOutOfRange);
  FrameSettings d = base;
  d.bit_depth = 12;
  auto st = applySettings(s->features(), *l, {}, d).status();
  EXPECT_EQ(st.code(), Code::kOutOfRange);
  EXPECT_NE(messageOf(st).find("Mono16"), std::string::npos) << st;  // lists what the camera offers
  FrameSettings r = base;
  r.roi = cv::Rect(2000, 0, 100, 100);
  EXPECT_EQ(applySettings(s->features(), *l, {}, r).status().code(), Code::kOutOfRange);
}

TEST(AravisSession, HardwareTriggerWritesTheLineAndRefusesOneTheCameraLacks) {
  auto s = connectFake();
  ASSERT_NE(s, nullptr);
  Features& f = s->features();
  ASSERT_TRUE(resetCamera(f).ok());
  auto l = readLimits(f, {});
  ASSERT_TRUE(l.ok());
  FrameSettings want = freeRun(0.01, 16);
  want.trigger = TriggerMode::Hardware;
  ASSERT_TRUE(applySettings(f, *l, {}, want).ok());
  EXPECT_EQ(*f.getEnum("TriggerSelector"), "FrameStart");
  EXPECT_EQ(*f.getEnum("TriggerSource"), "Line0");
  EXPECT_EQ(*f.getEnum("TriggerActivation"), "RisingEdge");
  EXPECT_EQ(*f.getEnum("TriggerMode"), "On");
  FrameSettings other_line = want;
  other_line.trigger_line = "Line7";
  auto st = applySettings(f, *l, {}, other_line).status();
  EXPECT_EQ(st.code(), Code::kOutOfRange);
  EXPECT_NE(messageOf(st).find("Line0, Software"), std::string::npos) << st;
  EXPECT_EQ(applySettings(f, *l, {.trigger_line = "Line7"}, want).status().code(), Code::kOutOfRange);
  FrameSettings falling = want;
  falling.trigger_activation = TriggerActivation::FallingEdge;
  st = applySettings(f, *l, {}, falling).status();
  EXPECT_EQ(st.code(), Code::kOutOfRange);  // the fake has RisingEdge only
  FrameSettings delayed = want;
  delayed.trigger_delay_s = 1e-3;
  st = applySettings(f, *l, {}, delayed).status();
  EXPECT_EQ(st.code(), Code::kOutOfRange) << st;  // the fake has no TriggerDelay
  EXPECT_NE(messageOf(st).find("trigger delay"), std::string::npos) << st;
  ASSERT_TRUE(resetCamera(f).ok());
  EXPECT_EQ(*f.getEnum("TriggerMode"), "Off");  // every selector
}

TEST(AravisSession, UnknownFeatureFromConfigIsNotFound) {
  auto s = connectFake();
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->features().setFromString("NoSuchFeature", "1").code(), Code::kNotFound);
  EXPECT_TRUE(s->features().setFromString("AcquisitionFrameRate", "50").ok());
  EXPECT_DOUBLE_EQ(*s->features().getFloat("AcquisitionFrameRate"), 50.0);
  EXPECT_EQ(s->features().setFromString("AcquisitionStart", "1").code(), Code::kInvalidArgument);
}

TEST(AravisStream, FakeFramesArriveWithTheRampAndConsecutiveBlockIds) {
  auto s = connectFake();
  ASSERT_NE(s, nullptr);
  Features& f = s->features();
  ASSERT_TRUE(resetCamera(f).ok());
  auto l = readLimits(f, {});
  ASSERT_TRUE(l.ok());
  const FrameSettings want = freeRun(0.01, 16, cv::Rect(0, 0, 64, 32));
  ASSERT_TRUE(applySettings(f, *l, {.frame_rate_hz = 100}, want).ok());
  auto stream = Stream::create(*s, {.buffer_count = 4});
  ASSERT_TRUE(stream.ok()) << stream.status();
  ASSERT_TRUE(f.execute("AcquisitionStart").ok());
  std::optional<uint64_t> last;
  int frames = 0;
  for (int i = 0; i < 200 && frames < 5; ++i) {
    auto b = (*stream)->pop(std::chrono::milliseconds(50));
    if (!b) continue;
    ASSERT_EQ(b->status, ARV_BUFFER_STATUS_SUCCESS);
    ASSERT_TRUE(b->decode_error.ok()) << b->decode_error;
    ASSERT_EQ(b->pixels.size(), cv::Size(64, 32));
    EXPECT_EQ(b->bit_depth, 16);
    const uint64_t id = b->block_id;
    EXPECT_EQ(b->pixels.at<uint16_t>(3, 5), uint16_t((256 * (5 + 3 + id)) % 65535)) << "block " << id;
    if (last) {
      EXPECT_EQ(id, *last % 65535 + 1);
    }
    last = id;
    ++frames;
  }
  ASSERT_TRUE(f.execute("AcquisitionStop").ok());
  EXPECT_EQ(frames, 5);
  EXPECT_GE((*stream)->counters().completed_buffers, 5u);
}

}  // namespace
}  // namespace mvhsi::drivers::aravis
