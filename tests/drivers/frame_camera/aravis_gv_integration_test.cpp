// SPDX-License-Identifier: Apache-2.0
// The Aravis backend against arv-fake-gv-camera-0.8 on 127.0.0.1: GVCP control and GVSP streaming over the
// real network stack (received with the packet socket disabled, as an unprivileged daemon does). The
// simulator honours the software trigger, fills the same diagonal ramp as the in-process fake, starts its
// 16-bit block ids at 65401 (so they wrap 65535 → 1 within a few hundred frames) and never resends packets.
// On a busy host the first burst of a stream can overflow the kernel's default socket buffer before Aravis
// enlarges it at the first packet, and the simulator does not resend: a frame may then arrive damaged
// (DataLoss), and the tests retry it as the sequencer does (frame_retries).
// Label integration; one simulator at a time (ctest RESOURCE_LOCK aravis_fake_gv_camera).
#include <gtest/gtest.h>

#include "drivers/frame_camera/aravis_frame_camera.h"
#include "tests/drivers/frame_camera/fake_gv_camera.h"

namespace mvhsi::drivers {
namespace {

using Code = absl::StatusCode;
using namespace std::chrono_literals;
using mvhsi::testing::FakeGvCamera;

class AravisGv : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch = std::filesystem::temp_directory_path() /
              ("mvhsi-aravis-" + std::to_string(::getpid()) + "-" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(scratch);
  }
  void TearDown() override {
    fake.reset();
    std::error_code ec;
    std::filesystem::remove_all(scratch, ec);
  }

  void startFake(FakeGvCamera::Options options = {}) {
    fake = std::make_unique<FakeGvCamera>(scratch, options);
    ASSERT_TRUE(fake->start()) << "arv-fake-gv-camera-0.8 did not come up on 127.0.0.1:3956";
  }

  AravisFrameCameraConfig config(TriggerMode trigger, cv::Rect roi = cv::Rect(0, 0, 1344, 1024)) const {
    AravisFrameCameraConfig c;
    c.connect.camera = fake ? fake->id() : "Aravis-GV01";
    c.camera_key = "aravis-ccd.yaml:9: devices.ccd.camera";
    c.initial.exposure_s = 0.01;
    c.initial.bit_depth = 16;
    c.initial.trigger = trigger;
    c.initial.roi = roi;
    c.stream.packet_socket = aravis::PacketSocket::Off;
    return c;
  }

  // One software-triggered frame, triggering again after a damaged one (at most `attempts` times).
  static StatusOr<Frame> triggeredFrame(AravisFrameCamera& cam, int attempts = 4) {
    StatusOr<Frame> f = absl::UnknownError("no attempt");
    for (int i = 0; i < attempts; ++i) {
      if (Status st = cam.trigger(); !st.ok()) return st;
      f = cam.waitFrame(3s);
      if (f.status().code() != Code::kDataLoss) return f;
    }
    return f;
  }

  std::filesystem::path scratch;
  std::unique_ptr<FakeGvCamera> fake;
  SteadyClock clock;
};

TEST_F(AravisGv, SoftwareTriggeredFullFramesArriveOneForEachTrigger) {
  startFake();
  AravisFrameCamera cam(config(TriggerMode::Software), clock);
  ASSERT_TRUE(cam.open().ok());
  EXPECT_EQ(std::get<std::string>(*cam.properties().get("transport")), "GigE Vision");
  ASSERT_TRUE(cam.startAcquisition().ok());
  std::optional<Frame> previous;
  for (int i = 0; i < 6; ++i) {
    auto f = triggeredFrame(cam);
    ASSERT_TRUE(f.ok()) << f.status();
    ASSERT_EQ(f->pixels.size(), cv::Size(1344, 1024));
    EXPECT_EQ(f->bit_depth, 16);
    if (previous) {  // one block id per trigger, and the ramp moves by 256 per block id
      ASSERT_GT(f->index, previous->index);
      const uint16_t step = uint16_t(256 * (f->index - previous->index));
      EXPECT_EQ(uint16_t(f->pixels.at<uint16_t>(100, 200) - previous->pixels.at<uint16_t>(100, 200)), step);
      EXPECT_GE(f->timestamp, previous->timestamp);
    } else {
      EXPECT_LE(f->index, 3u);
    }
    previous = std::move(*f);
  }
  const uint64_t damaged = cam.streamCounters().failures;
  EXPECT_EQ(previous->index, 5 + damaged);  // every trigger made exactly one frame, good or damaged
  // No trigger, no frame: a timeout while the camera still answers is DeadlineExceeded, not a disconnect.
  auto st = cam.waitFrame(300ms).status();
  EXPECT_EQ(st.code(), Code::kDeadlineExceeded) << st;
  EXPECT_EQ(cam.state(), DeviceState::Busy);
  ASSERT_TRUE(cam.stopAcquisition().ok());
  EXPECT_EQ(cam.streamCounters().completed_buffers, 6u);
}

TEST_F(AravisGv, BlockIdsWrapFrom65535ToOneWithoutAGapInTheIndex) {
  startFake();
  AravisFrameCameraConfig c = config(TriggerMode::FreeRun, cv::Rect(0, 0, 64, 64));
  c.settings.frame_rate_hz = 500;
  AravisFrameCamera cam(c, clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition(16).ok());
  std::optional<uint64_t> last;
  uint64_t gaps = 0, damaged = 0;
  for (int i = 0; i < 250; ++i) {  // the simulator starts at 65401: this crosses 65535 → 1
    auto f = cam.waitFrame(2s);
    if (f.status().code() == Code::kDataLoss) {
      ++damaged;
      continue;
    }
    ASSERT_TRUE(f.ok()) << f.status();
    if (last) {
      ASSERT_GT(f->index, *last);
      gaps += f->index - *last - 1;
    }
    last = f->index;
  }
  ASSERT_TRUE(cam.stopAcquisition().ok());
  // A gap in the index is a damaged frame or one Aravis reports as never seen: the unwrapping adds none.
  const aravis::StreamCounters counters = cam.streamCounters();
  EXPECT_LE(gaps, damaged + counters.missing_frames + counters.underruns);
  EXPECT_GE(*last, 249u - damaged);
}

TEST_F(AravisGv, ATriggerModeLeftOnByTheLastClientIsCleared) {
  startFake();
  {  // A previous client leaves the camera waiting for software triggers.
    auto other = aravis::Session::connect({.camera = fake->id()}, {});
    ASSERT_TRUE(other.ok()) << other.status();
    ASSERT_TRUE((*other)->features().setEnum("TriggerSource", "Software").ok());
    ASSERT_TRUE((*other)->features().setEnum("TriggerMode", "On").ok());
  }
  AravisFrameCamera cam(config(TriggerMode::FreeRun, cv::Rect(0, 0, 256, 256)), clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition().ok());
  auto f = cam.waitFrame(3s);
  if (f.status().code() == Code::kDataLoss) f = cam.waitFrame(3s);
  EXPECT_TRUE(f.ok()) << f.status();  // without the reset at open: no frame ever
}

TEST_F(AravisGv, ASecondControllerIsRefusedAndTheFirstKeepsStreaming) {
  startFake();
  AravisFrameCamera first(config(TriggerMode::Software, cv::Rect(0, 0, 256, 256)), clock);
  ASSERT_TRUE(first.open().ok());
  AravisFrameCameraConfig c = config(TriggerMode::Software);
  c.id = "ccd2";
  AravisFrameCamera second(c, clock);
  auto st = second.open();
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_NE(messageOf(st).find("controlled by another application"), std::string::npos) << st;
  EXPECT_EQ(second.state(), DeviceState::Closed);
  ASSERT_TRUE(first.startAcquisition().ok());
  auto f = triggeredFrame(first);
  EXPECT_TRUE(f.ok()) << f.status();
}

TEST_F(AravisGv, LostPacketsAreDataLossWithTheStreamStatistics) {
  startFake({.lost_per_thousand = 10});  // 1 %: no 1344×1024 frame (≈ 1,970 packets) arrives whole
  AravisFrameCamera cam(config(TriggerMode::Software), clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition().ok());
  int damaged = 0;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(cam.trigger().ok());
    auto f = cam.waitFrame(3s);
    if (f.status().code() == Code::kDeadlineExceeded) continue;  // leader and trailer both lost: never seen
    ASSERT_EQ(f.status().code(), Code::kDataLoss) << f.status();
    EXPECT_NE(messageOf(f.status()).find("packets missing"), std::string::npos) << f.status();
    ++damaged;
  }
  EXPECT_GE(damaged, 1);
  EXPECT_EQ(cam.state(), DeviceState::Busy);  // loss is not a disconnect
  const aravis::StreamCounters c = cam.streamCounters();
  EXPECT_EQ(c.completed_buffers, 0u);
  EXPECT_GE(c.failures, uint64_t(damaged));
  EXPECT_GT(c.missing_packets, 0u);
  EXPECT_EQ(std::get<int64_t>(*cam.properties().get("stream_failures")), int64_t(c.failures));
}

TEST_F(AravisGv, ReconnectsAfterTheCameraIsKilledAndRestarted) {
  startFake();
  AravisFrameCamera cam(config(TriggerMode::Software, cv::Rect(0, 0, 256, 256)), clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition().ok());
  ASSERT_TRUE(triggeredFrame(cam).ok());
  fake->kill();  // mid-stream, like a power cut
  // The trigger command itself may already fail; otherwise the frame never comes and the register probe
  // after the timeout finds the camera gone.
  Status st = cam.trigger();
  if (st.ok()) st = cam.waitFrame(1s).status();
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_EQ(cam.state(), DeviceState::Disconnected);
  EXPECT_EQ(cam.waitFrame(10s).status().code(), Code::kUnavailable);  // at once, not after 10 s
  EXPECT_EQ(cam.configure(cam.settings()).status().code(), Code::kUnavailable);
  ASSERT_TRUE(fake->start());
  Status opened;
  for (int attempt = 0; attempt < 20; ++attempt) {  // as the device manager retries in the background
    opened = cam.open();
    if (opened.ok()) break;
    std::this_thread::sleep_for(500ms);
  }
  ASSERT_TRUE(opened.ok()) << opened;
  ASSERT_TRUE(cam.startAcquisition().ok());
  auto f = triggeredFrame(cam);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->index, cam.streamCounters().failures);  // a new acquisition counts from 0 again
}

TEST_F(AravisGv, ACameraThatIsNotThereNamesTheConfigKey) {
  AravisFrameCamera cam(config(TriggerMode::Software), clock);  // no simulator running
  auto st = cam.open();
  EXPECT_TRUE(st.code() == Code::kNotFound || st.code() == Code::kUnavailable) << st;
  EXPECT_NE(messageOf(st).find("aravis-ccd.yaml:9: devices.ccd.camera"), std::string::npos) << st;
  EXPECT_EQ(cam.state(), DeviceState::Closed);
}

}  // namespace
}  // namespace mvhsi::drivers
