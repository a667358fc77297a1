// SPDX-License-Identifier: Apache-2.0
// aravis_fake_report: the Aravis backend against arv-fake-gv-camera-0.8 on 127.0.0.1, for docs/drivers/
// aravis.md (a report, not a timing benchmark). At 1344×1024 Mono16, with no loss and with the simulator
// dropping 1 and 10 GVSP packets per thousand (-r 1, -r 10):
//   free run  frames per second received whole and damaged, and frames never seen, over --seconds;
//   capture   what the sequencer does: --frames steps, each one snap() (software trigger) retried once on
//             DataLoss or DeadlineExceeded (frame_retries: 1), so how many steps succeed and how long a
//             step takes;
// then a second controller (how long until it is refused), and the reconnect: the simulator killed
// mid-stream, the time until the backend reports Unavailable, and, once it is restarted, the time until
// open() succeeds and the first frame after it (--trials times). Packet socket off, as an unprivileged daemon
// runs. Prints Markdown.
//
//   bench/drivers/aravis_fake_report [--seconds 8] [--frames 20] [--trials 3]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "drivers/frame_camera/aravis_frame_camera.h"
#include "tests/drivers/frame_camera/fake_gv_camera.h"

namespace {

using namespace mvhsi;
using namespace mvhsi::drivers;
using Code = absl::StatusCode;
using mvhsi::testing::FakeGvCamera;
using Seconds = std::chrono::duration<double>;
using std::chrono::steady_clock;

struct Options {
  double seconds = 8;
  int frames = 20;
  int trials = 3;
};

AravisFrameCameraConfig cameraConfig(TriggerMode trigger) {
  AravisFrameCameraConfig c;
  c.connect.camera = FakeGvCamera::address();
  c.initial.exposure_s = 0.01;
  c.initial.bit_depth = 16;
  c.initial.trigger = trigger;
  c.initial.roi = cv::Rect(0, 0, 1344, 1024);
  c.stream.packet_socket = aravis::PacketSocket::Off;
  return c;
}

struct FreeRun {
  double good_fps = 0, damaged_fps = 0;
  uint64_t good = 0, damaged = 0, never_seen = 0;
  aravis::StreamCounters counters;
};

FreeRun freeRun(double seconds) {
  SteadyClock clock;
  AravisFrameCamera cam(cameraConfig(TriggerMode::FreeRun), clock);
  FreeRun r;
  if (!cam.open().ok() || !cam.startAcquisition(8).ok()) return r;
  std::optional<uint64_t> first, last;
  const auto t0 = steady_clock::now();
  while (Seconds(steady_clock::now() - t0).count() < seconds) {
    auto f = cam.waitFrame(std::chrono::seconds(2));
    if (f.ok()) {
      ++r.good;
      if (!first) first = f->index;
      last = f->index;
    } else if (f.status().code() == Code::kDataLoss) {
      ++r.damaged;
    }
  }
  const double t = Seconds(steady_clock::now() - t0).count();
  (void)cam.stopAcquisition();
  r.counters = cam.streamCounters();
  r.good_fps = double(r.good) / t;
  r.damaged_fps = double(r.damaged) / t;
  r.never_seen = r.counters.missing_frames;
  return r;
}

struct Capture {
  int steps = 0, succeeded = 0, retried = 0;
  double seconds_per_step = 0;
  std::string first_failure;
};

Capture capture(int frames) {
  SteadyClock clock;
  AravisFrameCamera cam(cameraConfig(TriggerMode::Software), clock);
  Capture c;
  if (Status st = cam.open(); !st.ok()) {
    c.first_failure = messageOf(st);
    return c;
  }
  const auto t0 = steady_clock::now();
  for (int i = 0; i < frames; ++i) {
    ++c.steps;
    StatusOr<Frame> f = cam.snap(std::chrono::seconds(2));
    const Code code = f.status().code();
    if (!f.ok() && (code == Code::kDataLoss || code == Code::kDeadlineExceeded)) {
      ++c.retried;
      f = cam.snap(std::chrono::seconds(2));
    }
    if (f.ok()) {
      ++c.succeeded;
    } else if (c.first_failure.empty()) {
      c.first_failure = messageOf(f.status());
    }
  }
  c.seconds_per_step = Seconds(steady_clock::now() - t0).count() / frames;
  return c;
}

struct Reconnect {
  double detect_s = -1, reopen_s = -1, first_frame_s = -1;
};

Reconnect reconnect(FakeGvCamera& fake) {
  SteadyClock clock;
  AravisFrameCameraConfig config = cameraConfig(TriggerMode::Software);
  config.initial.roi = cv::Rect(0, 0, 256, 256);
  AravisFrameCamera cam(config, clock);
  Reconnect r;
  if (!cam.open().ok() || !cam.startAcquisition().ok()) return r;
  for (int i = 0; i < 3; ++i)
    if (cam.trigger().ok() && cam.waitFrame(std::chrono::seconds(2)).ok()) break;
  fake.kill();
  const auto killed = steady_clock::now();
  for (;;) {  // what a capture in progress sees: triggers and frame waits until one says Unavailable
    Status st = cam.trigger();
    if (st.ok()) st = cam.waitFrame(std::chrono::seconds(1)).status();
    if (st.code() == Code::kUnavailable) break;
    if (Seconds(steady_clock::now() - killed).count() > 30) return r;
  }
  r.detect_s = Seconds(steady_clock::now() - killed).count();
  if (!fake.start()) return r;
  const auto restarted = steady_clock::now();
  while (!cam.open().ok()) {  // the device manager's retry, here every 100 ms
    if (Seconds(steady_clock::now() - restarted).count() > 30) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  r.reopen_s = Seconds(steady_clock::now() - restarted).count();
  if (!cam.startAcquisition().ok()) return r;
  for (int i = 0; i < 4; ++i)
    if (cam.trigger().ok() && cam.waitFrame(std::chrono::seconds(2)).ok()) {
      r.first_frame_s = Seconds(steady_clock::now() - restarted).count();
      break;
    }
  (void)cam.stopAcquisition();
  return r;
}

// A second controller while the first holds the camera: how long until open() refuses, and the message.
std::pair<double, std::string> secondController() {
  SteadyClock clock;
  AravisFrameCameraConfig config = cameraConfig(TriggerMode::Software);
  AravisFrameCamera first(config, clock);
  if (Status st = first.open(); !st.ok()) return {-1, "first open failed: " + messageOf(st)};
  config.id = "ccd2";
  AravisFrameCamera second(config, clock);
  const auto t0 = steady_clock::now();
  const Status st = second.open();
  return {Seconds(steady_clock::now() - t0).count(), st.ok() ? "not refused" : st.ToString()};
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--seconds")) o.seconds = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--frames")) o.frames = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--trials")) o.trials = std::atoi(argv[i + 1]);
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  const auto scratch =
      std::filesystem::temp_directory_path() / ("mvhsi-aravis-report-" + std::to_string(::getpid()));
  std::filesystem::create_directories(scratch);
  std::string load;
  std::getline(std::ifstream("/proc/loadavg"), load);
  std::printf(
      "Aravis %u.%u.%u, arv-fake-gv-camera-0.8 on 127.0.0.1, 1344x1024 Mono16, packet socket off, "
      "%d cores, /proc/loadavg at start: %s\n",
      arv_get_major_version(), arv_get_minor_version(), arv_get_micro_version(),
      int(std::thread::hardware_concurrency()), load.c_str());
  std::printf(
      "\n| -r (per 1000) | free run: whole fps | damaged fps | never seen | Aravis packets missing / resend "
      "requested / resent "
      "| capture (snap, 1 retry): steps ok | retried | s per step |\n|---|---|---|---|---|---|---|---|\n");
  std::vector<std::string> failures;
  for (int lost : {0, 1, 10}) {
    FakeGvCamera fake(scratch, {.lost_per_thousand = lost});
    if (!fake.start()) {
      std::printf("| %d | simulator did not start | | | | | | |\n", lost);
      continue;
    }
    const FreeRun f = freeRun(o.seconds);
    const Capture c = capture(o.frames);
    std::printf("| %d | %.1f | %.1f | %llu | %llu / %llu / %llu | %d / %d | %d | %.3f |\n", lost, f.good_fps,
                f.damaged_fps, (unsigned long long)f.never_seen,
                (unsigned long long)f.counters.missing_packets,
                (unsigned long long)f.counters.resend_requests, (unsigned long long)f.counters.resent_packets,
                c.succeeded, c.steps, c.retried, c.seconds_per_step);
    if (!c.first_failure.empty())
      failures.push_back("- first failed step at -r " + std::to_string(lost) + ": " + c.first_failure);
  }
  for (const std::string& line : failures) std::printf("\n%s\n", line.c_str());
  FakeGvCamera fake(scratch, {});
  if (fake.start()) {
    const auto [refused_s, message] = secondController();
    std::printf("\nsecond controller: refused after %.2f s: %s\n", refused_s, message.c_str());
    fake.kill();
  }
  std::printf(
      "\n| trial | kill → Unavailable (s) | restart → open() ok (s) | restart → first frame (s) |\n"
      "|---|---|---|---|\n");
  for (int t = 1; t <= o.trials; ++t) {
    if (!fake.start()) break;
    const Reconnect r = reconnect(fake);
    std::printf("| %d | %.2f | %.2f | %.2f |\n", t, r.detect_s, r.reopen_s, r.first_frame_s);
    fake.kill();
  }
  std::error_code ec;
  std::filesystem::remove_all(scratch, ec);
  return 0;
}
