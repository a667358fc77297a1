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

#include <mutex>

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
    c.connect.camera = FakeGvCamera::address();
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
  // The device's identity is now the camera that answered, not the config's placeholder model.
  const auto reported = [&](const char* name) { return std::get<std::string>(*cam.properties().get(name)); };
  EXPECT_EQ(cam.info().model, reported("camera_vendor") + " " + reported("camera_model"));
  EXPECT_EQ(cam.info().serial, "GV01");
  EXPECT_EQ(cam.info().firmware, reported("camera_firmware"));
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

// What a free run of `frames` frames delivered: whole and damaged frames, and whether every whole frame's
// stream statistics agreed with what came before it.
struct FreeRunTally {
  int whole = 0, damaged = 0, timeouts = 0;
  uint64_t last_index = 0;
  StreamStatistics last_stream;
  std::string first_damage;
};

FreeRunTally freeRun(AravisFrameCamera& cam, int frames) {
  FreeRunTally t;
  for (int i = 0; i < frames; ++i) {
    auto f = cam.waitFrame(2s);
    if (f.status().code() == Code::kDataLoss) {
      if (t.first_damage.empty()) t.first_damage = messageOf(f.status());
      ++t.damaged;
      continue;
    }
    if (f.status().code() == Code::kDeadlineExceeded) {
      ++t.timeouts;
      continue;
    }
    EXPECT_TRUE(f.ok()) << f.status();
    if (!f.ok()) break;
    EXPECT_EQ(f->pixels.size(), cv::Size(1344, 1024));
    EXPECT_EQ(f->bit_depth, 16);
    // The frame carries the stream's counters as of itself: every damaged frame before it is counted.
    EXPECT_GE(f->stream.completed_frames, uint64_t(t.whole + 1));
    EXPECT_GE(f->stream.failed_frames, uint64_t(t.damaged));
    EXPECT_EQ(f->timestamp_source, TimestampSource::Host);
    ++t.whole;
    t.last_index = f->index;
    t.last_stream = f->stream;
  }
  return t;
}

TEST_F(AravisGv, FreeRunStreamsWholeFullFramesOfMono16) {
  startFake();
  AravisFrameCamera cam(config(TriggerMode::FreeRun), clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition(8).ok());
  const FreeRunTally t = freeRun(cam, 24);
  ASSERT_TRUE(cam.stopAcquisition().ok());
  const aravis::StreamCounters c = cam.streamCounters();
  // Without loss a damaged frame can only be the kernel's socket buffer overflowing (see the top).
  EXPECT_GE(t.whole, 20) << t.first_damage;
  EXPECT_EQ(t.timeouts, 0);
  EXPECT_GE(c.completed_buffers, uint64_t(t.whole));  // and any not popped before the stop
  EXPECT_EQ(c.resent_packets, 0u);
  EXPECT_EQ(cam.transportStatistics().at("frames"), t.whole);
}

TEST_F(AravisGv, OneLostPacketPerThousandDamagesMostFramesAndTheStatisticsSaySo) {
  // -r 1: a 1344×1024 frame is ≈ 1,970 packets, so it arrives whole with P ≈ 0.999^1970 ≈ 14 %; the
  // simulator never resends, so Aravis' resend requests go unanswered and the frame is closed damaged.
  startFake({.lost_per_thousand = 1});
  AravisFrameCamera cam(config(TriggerMode::FreeRun), clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition(8).ok());
  const FreeRunTally t = freeRun(cam, 30);
  ASSERT_TRUE(cam.stopAcquisition().ok());
  EXPECT_GE(t.damaged, 10);  // P(fewer) < 10⁻⁶
  EXPECT_NE(t.first_damage.find("packets missing"), std::string::npos) << t.first_damage;
  EXPECT_NE(t.first_damage.find("retry the frame"), std::string::npos) << t.first_damage;
  EXPECT_EQ(cam.state(), DeviceState::Ready);  // loss is not a disconnect
  const aravis::StreamCounters c = cam.streamCounters();
  EXPECT_GE(c.failures, uint64_t(t.damaged));  // and any not popped before the stop
  EXPECT_GE(c.completed_buffers, uint64_t(t.whole));
  EXPECT_GT(c.missing_packets, 0u);
  EXPECT_GT(c.resend_requests, 0u);  // Aravis asked …
  EXPECT_EQ(c.resent_packets, 0u);   // … and the simulator cannot resend
  EXPECT_LE(t.last_stream.failed_frames, c.failures);
  const TransportStatistics stats = cam.transportStatistics();
  EXPECT_EQ(stats.at("damaged_frames"), t.damaged);
  EXPECT_GT(stats.at("missing_packets"), 0);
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
    auto other = aravis::Session::connect({.camera = FakeGvCamera::address()}, {});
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
  const auto t0 = std::chrono::steady_clock::now();
  auto st = second.open();
  const double refused_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  RecordProperty("refused_s", std::to_string(refused_s));
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_NE(messageOf(st).find("ccd2 (aravis): "), std::string::npos) << st;
  EXPECT_NE(messageOf(st).find("controlled by another application"), std::string::npos) << st;
  EXPECT_NE(messageOf(st).find("close it"), std::string::npos) << st;
  EXPECT_LT(refused_s, 10.0);  // Aravis' own tries to take the channel, then the refusal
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
  std::vector<StateChange> changes;  // outlives the camera, whose close() still reports
  std::mutex changes_mutex;
  AravisFrameCamera cam(config(TriggerMode::Software, cv::Rect(0, 0, 256, 256)), clock);
  cam.setStateObserver([&](const DeviceInfo&, const StateChange& c) {
    std::lock_guard lock(changes_mutex);
    changes.push_back(c);
  });
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition().ok());
  ASSERT_TRUE(triggeredFrame(cam).ok());
  fake->kill();  // mid-stream, like a power cut
  const auto killed = std::chrono::steady_clock::now();
  // The trigger command itself may already fail; otherwise the frame never comes and the register probe
  // after the timeout finds the camera gone.
  Status st = cam.trigger();
  if (st.ok()) st = cam.waitFrame(1s).status();
  const auto detected = std::chrono::steady_clock::now();
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_NE(messageOf(st).find("open() reconnects"), std::string::npos) << st;
  EXPECT_EQ(cam.state(), DeviceState::Disconnected);
  EXPECT_LT(detected - killed, 6s);  // one GVCP command's retries (5 × 500 ms), not more
  {
    std::lock_guard lock(changes_mutex);
    ASSERT_FALSE(changes.empty());
    EXPECT_EQ(changes.back().to, DeviceState::Disconnected);
    EXPECT_FALSE(changes.back().reason.empty());
  }
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(cam.waitFrame(10s).status().code(), Code::kUnavailable);  // at once, not after 10 s
  EXPECT_EQ(cam.configure(cam.settings()).status().code(), Code::kUnavailable);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 500ms);
  // Reopening the dead camera fails within close_timeout (1 s), not after the ~10 s Aravis takes to let go
  // of the old connection's objects (their last GVCP writes time out): the caller retries.
  const auto reopen_t0 = std::chrono::steady_clock::now();
  const Status reopened = cam.open();
  const auto reopen_took = std::chrono::steady_clock::now() - reopen_t0;
  EXPECT_EQ(reopened.code(), Code::kUnavailable) << reopened;
  EXPECT_NE(messageOf(reopened).find("still being released"), std::string::npos) << reopened;
  EXPECT_LT(reopen_took, 2s);
  RecordProperty("reopen_dead_s", std::to_string(std::chrono::duration<double>(reopen_took).count()));
  ASSERT_TRUE(fake->start());
  const auto restarted = std::chrono::steady_clock::now();
  Status opened;
  // As the device manager retries in the background; bounded by the clock, as one attempt on a camera not
  // yet answering can itself take a GVCP timeout.
  while (!(opened = cam.open()).ok() && std::chrono::steady_clock::now() - restarted < 15s)
    std::this_thread::sleep_for(250ms);
  ASSERT_TRUE(opened.ok()) << opened;
  const auto reconnected = std::chrono::steady_clock::now();
  ASSERT_TRUE(cam.startAcquisition().ok());
  auto f = triggeredFrame(cam);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->index, cam.streamCounters().failures);  // a new acquisition counts from 0 again
  const double reconnect_s = std::chrono::duration<double>(reconnected - restarted).count();
  RecordProperty("detect_s", std::to_string(std::chrono::duration<double>(detected - killed).count()));
  RecordProperty("reconnect_s", std::to_string(reconnect_s));
  EXPECT_LT(reconnect_s, 10.0);  // same object, same process: no daemon restart
  EXPECT_EQ(cam.transportStatistics().at("disconnects"), 1);
}

TEST_F(AravisGv, CloseOnACameraThatDiedMidStreamIsBounded) {
  startFake();
  AravisFrameCameraConfig c = config(TriggerMode::FreeRun, cv::Rect(0, 0, 256, 256));
  c.close_timeout = 500ms;
  AravisFrameCamera cam(c, clock);
  ASSERT_TRUE(cam.open().ok());
  ASSERT_TRUE(cam.startAcquisition().ok());
  (void)cam.waitFrame(2s);  // streaming (whether this first frame arrived whole does not matter here)
  fake->kill();  // nobody has noticed yet: close() must stop a stream on a camera that no longer answers
  const auto t0 = std::chrono::steady_clock::now();
  cam.close();
  const auto took = std::chrono::steady_clock::now() - t0;
  RecordProperty("close_s", std::to_string(std::chrono::duration<double>(took).count()));
  EXPECT_LT(took, 1500ms);  // close_timeout plus scheduling, not the GVCP timeouts (≈ 2.5 s per write)
  EXPECT_EQ(cam.state(), DeviceState::Closed);
}

// The daemon's shutdown destroys the camera: it must not wait out the ~12 s of GVCP timeouts Aravis spends
// releasing a camera that died mid-stream (systemd would kill the daemon first).
TEST_F(AravisGv, DestroyingACameraThatDiedMidStreamIsBounded) {
  startFake();
  AravisFrameCameraConfig c = config(TriggerMode::FreeRun, cv::Rect(0, 0, 256, 256));
  c.close_timeout = 500ms;
  auto cam = std::make_unique<AravisFrameCamera>(c, clock);
  ASSERT_TRUE(cam->open().ok());
  ASSERT_TRUE(cam->startAcquisition().ok());
  (void)cam->waitFrame(2s);
  fake->kill();
  const auto t0 = std::chrono::steady_clock::now();
  cam.reset();
  const auto took = std::chrono::steady_clock::now() - t0;
  RecordProperty("destroy_s", std::to_string(std::chrono::duration<double>(took).count()));
  EXPECT_LT(took, 1500ms);  // close_timeout plus scheduling
  // A new connection in the same process is not disturbed by the old one still being released.
  ASSERT_TRUE(fake->start());
  AravisFrameCamera again(config(TriggerMode::Software), clock);
  Status opened;
  const auto restarted = std::chrono::steady_clock::now();
  while (!(opened = again.open()).ok() && std::chrono::steady_clock::now() - restarted < 15s)
    std::this_thread::sleep_for(250ms);
  ASSERT_TRUE(opened.ok()) << opened;
  ASSERT_TRUE(again.startAcquisition().ok());
  auto f = triggeredFrame(again);
  EXPECT_TRUE(f.ok()) << f.status();
}

TEST_F(AravisGv, ACameraThatIsNotThereNamesTheConfigKey) {
  AravisFrameCamera cam(config(TriggerMode::Software), clock);  // no simulator running
  auto st = cam.open();
  EXPECT_EQ(st.code(), Code::kNotFound) << st;
  EXPECT_NE(messageOf(st).find("no GigE Vision camera answers at 127.0.0.1"), std::string::npos) << st;
  EXPECT_NE(messageOf(st).find("aravis-ccd.yaml:9: devices.ccd.camera"), std::string::npos) << st;
  EXPECT_EQ(cam.state(), DeviceState::Closed);
}

}  // namespace
}  // namespace mvhsi::drivers
