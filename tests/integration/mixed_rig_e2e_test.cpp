// SPDX-License-Identifier: Apache-2.0
// End to end on a mixed rig: the real mvhsid whose CCD is the `aravis` backend talking to Aravis' GigE
// Vision simulator (arv-fake-gv-camera-0.8 on 127.0.0.1, packet socket off) and whose LCTF is the `varispec`
// backend on a pseudo-terminal served by the VariSpec protocol simulator in this process; the DSLR, lamp
// and trigger are simulated. A real CCD has no simulated white tile and sees the room, so the references
// are operator prompts, acknowledged with `mvhsictl ack`. Then the camera is killed mid-sweep and
// restarted. Label integration; one fake camera at a time (ctest RESOURCE_LOCK aravis_fake_gv_camera).
#include <fmt/ranges.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>

#include "core/base/sha256.h"
#include "core/io/tiff.h"
#include "drivers/transport/pty_device_host.h"
#include "drivers/tunable_filter/varispec_device_sim.h"
#include "tests/drivers/frame_camera/fake_gv_camera.h"
#include "tests/integration/mvhsid_test.h"

namespace mvhsi::testing {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using ::testing::HasSubstr;

constexpr int kWidth = 640, kHeight = 480;  // the configured ROI, cut from the simulator's 2048² sensor

std::string mixedRigConfig(const std::string& lctf_port) {
  return fmt::format(R"(
rig: {{name: mixed-rig}}
simulation: {{renderer: synthetic, seed: 3}}
devices:
  dslr: {{backend: sim, width: 1072, height: 712, transfer_ms: 100, shutter_lag_ms: 20}}
  ccd: {{backend: aravis, camera: "{}", packet_socket: "off", roi_width: {}, roi_height: {},
         exposure_s: 0.05, close_timeout_ms: 500}}
  lctf: {{backend: varispec, port: "{}", settle_ms: 20, answer_timeout_ms: 600}}
  lamp: {{backend: sim, switching_ms: 20}}
  trigger: {{backend: sim}}
sequencer: {{mode: lctf, wavelengths_nm: [520, 560, 600], exposure_s: 0.05, frame_retries: 2,
            frame_timeout_margin_s: 1}}
storage: {{reserve_mb: 1}}
processing: {{enabled: false}}
)",
                     FakeGvCamera::address(), kWidth, kHeight, lctf_port);
}

class MixedRigE2eTest : public MvhsidTest {
 protected:
  MixedRigE2eTest() : MvhsidTest("mvhsi-mixed-") {}

  void SetUp() override {
    MvhsidTest::SetUp();
    camera_ = std::make_unique<FakeGvCamera>(dir_, FakeGvCamera::Options{});
    ASSERT_TRUE(camera_->start()) << "arv-fake-gv-camera-0.8 did not bind 127.0.0.1:3956 (another running?)";
    auto host = drivers::transport::PtyDeviceHost::start(filter_, clock_, (dir_ / "ttyVARISPEC").string());
    ASSERT_TRUE(host.ok()) << host.status();
    pty_ = std::move(*host);
  }
  void TearDown() override {
    MvhsidTest::TearDown();  // the daemon first: it holds the camera and the pty
    pty_.reset();
    camera_.reset();
  }

  json devices() {
    const Result r = mvhsictl({"--json", "devices"});
    EXPECT_EQ(r.code, 0) << r.err;
    const json j = json::parse(r.out, nullptr, false);
    return j.is_discarded() ? json::object() : j;
  }
  json device(const std::string& role) {
    for (const json& d : devices().value("devices", json::array()))
      if (d.value("role", "") == role) return d;
    return json::object();
  }
  bool connected(const std::string& role) {
    return device(role).value("connection", "") == "CONNECTION_STATE_CONNECTED";
  }
  json manifest(const std::string& id) {
    auto text = readFile(data_ / "captures" / id / "manifest.json");
    EXPECT_TRUE(text.ok()) << text.status();
    return text.ok() ? json::parse(*text) : json::object();
  }
  // Every file the manifest lists is on disk with its checksum; returns their paths.
  std::set<std::string> verifiedFiles(const json& m) {
    std::set<std::string> paths;
    for (const json& f : m["files"]) {
      const std::string path = f["path"];
      auto sha = sha256File(data_ / "captures" / m["capture_id"].get<std::string>() / path);
      EXPECT_TRUE(sha.ok()) << path;
      if (sha.ok()) {
        EXPECT_EQ(*sha, f["sha256"].get<std::string>()) << path;
      }
      paths.insert(path);
    }
    return paths;
  }
  // Runs a background `mvhsictl --json capture`, acknowledging each operator prompt once; returns the
  // actions asked for.
  std::vector<std::string> ackPrompts(Process& capture, std::chrono::seconds timeout) {
    std::vector<std::string> actions;
    std::set<std::string> acked;
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (capture.running() && std::chrono::steady_clock::now() < until) {
      ackNewPrompts(capture, acked, actions);
      std::this_thread::sleep_for(20ms);
    }
    return actions;
  }
  // Acknowledges the prompts `capture` printed that are not in `acked` yet, adding their actions.
  void ackNewPrompts(const Process& capture, std::set<std::string>& acked,
                     std::vector<std::string>& actions) {
    for (const json& e : events(capture)) {
      if (e.value("type", "") != "OPERATOR_PROMPT") continue;
      if (!acked.insert(e.value("prompt_id", json()).dump()).second) continue;  // uint64: a JSON string
      actions.push_back(e.value("prompt_action", ""));
      const Result ack = mvhsictl({"ack"});
      EXPECT_EQ(ack.code, 0) << ack.err;
    }
  }
  // The W commands the filter received, as wavelengths.
  std::vector<double> tunes() const {
    std::vector<double> nm;
    for (const std::string& c : filter_.commandLog())
      if (c.size() > 2 && c[0] == 'W' && c[1] == ' ') nm.push_back(std::stod(c.substr(2)));
    return nm;
  }

  SteadyClock clock_;
  drivers::VarispecDeviceSim filter_{drivers::VarispecSimConfig{.tune_time = 10ms}};
  std::unique_ptr<drivers::transport::PtyDeviceHost> pty_;
  std::unique_ptr<FakeGvCamera> camera_;
};

// The diagonal ramp of Aravis' simulator: constant along each anti-diagonal (x + y), not flat.
void expectFakeCameraPattern(const fs::path& tiff) {
  auto img = io::readTiff(tiff);
  ASSERT_TRUE(img.ok()) << img.status();
  ASSERT_EQ(img->type(), CV_16UC1);
  EXPECT_EQ(img->cols, kWidth);
  EXPECT_EQ(img->rows, kHeight);
  int off_diagonal = 0;
  for (int y = 0; y + 1 < img->rows; y += 7)
    for (int x = 0; x + 1 < img->cols; x += 5)
      off_diagonal += img->at<uint16_t>(y, x + 1) != img->at<uint16_t>(y + 1, x);
  EXPECT_EQ(off_diagonal, 0) << tiff;
  double lo = 0, hi = 0;
  cv::minMaxLoc(*img, &lo, &hi);
  EXPECT_GT(hi, lo) << tiff;
}

TEST_F(MixedRigE2eTest, CapturesThroughTheFakeCameraAndTheVarispecThenSurvivesTheCameraDying) {
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_NO_FATAL_FAILURE(startDaemonWith(mixedRigConfig(pty_->path())));
  ASSERT_TRUE(waitFor([&] { return connected("ccd") && connected("lctf"); }, 20s)) << devices().dump();
  const json ccd = device("ccd"), lctf = device("lctf");
  EXPECT_EQ(ccd.value("backend", ""), "aravis");
  EXPECT_EQ(lctf.value("backend", ""), "varispec");
  EXPECT_EQ(device("dslr").value("backend", ""), "sim");
  const Result listing = mvhsictl({"devices"});
  RecordProperty("devices", listing.out);
  EXPECT_THAT(listing.out, HasSubstr("aravis"));
  EXPECT_THAT(listing.out, HasSubstr("varispec"));

  // A subject capture with its white and dark references: the operator places the tile and caps the lens.
  Process capture(ctl({"--json", "capture", "--white", "--dark", "--no-processing"}), dir_ / "capture.out",
                  dir_ / "capture.err");
  const std::vector<std::string> actions = ackPrompts(capture, 30s);
  ASSERT_EQ(capture.wait(5s), 0) << capture.err() << daemon_->err();
  EXPECT_THAT(actions, ::testing::IsSupersetOf({"place_white_tile", "cap_lens"}));
  RecordProperty("prompts", fmt::format("{}", fmt::join(actions, ",")));
  const std::string id = events(capture).back().value("capture_id", "");
  ASSERT_FALSE(id.empty()) << capture.out();
  json m = manifest(id);
  EXPECT_EQ(m["state"], "complete");
  EXPECT_EQ(m["devices"]["ccd"]["backend"], "aravis");
  EXPECT_EQ(m["devices"]["ccd"]["serial"], "GV01") << m["devices"]["ccd"].dump();  // the camera's own
  EXPECT_EQ(m["devices"]["lctf"]["backend"], "varispec");
  const std::set<std::string> files = verifiedFiles(m);
  EXPECT_EQ(files.size(), 1u + 3u * 3u);  // the DSLR, then a band, a white and a dark per wavelength
  ASSERT_EQ(m["bands"].size(), 3u);
  for (const json& b : m["bands"]) {
    for (const char* key : {"file", "white", "dark"}) {
      const std::string file = b.value(key, "");
      EXPECT_TRUE(files.count(file)) << key << " " << file;
      expectFakeCameraPattern(data_ / "captures" / id / file);
    }
    // Each frame is one acquisition on the fake camera's stream: one whole frame, nothing lost.
    for (const char* key : {"stream", "white_stream", "dark_stream"}) {
      ASSERT_TRUE(b.contains(key)) << key;
      EXPECT_EQ(b[key]["completed_frames"], 1) << key;
      EXPECT_EQ(b[key]["lost_frames"], 0) << key;
    }
  }
  // The filter was tuned to every band, for the band and for its white.
  const std::vector<double> tuned = tunes();
  for (double nm : {520.0, 560.0, 600.0})
    EXPECT_GE(std::count(tuned.begin(), tuned.end(), nm), 2) << nm << " nm";
  const Result show = mvhsictl({"show", id});
  EXPECT_THAT(show.out, HasSubstr("frames    stream: frames completed / failed / lost"));
  EXPECT_THAT(show.out, HasSubstr("spectral/band_01_560nm.tiff"));

  // The camera dies mid-sweep: the capture fails naming the CCD, the frames it wrote stay verifiable.
  Process doomed(ctl({"--json", "capture", "--wavelengths", "520,540,560,580,600", "--exposure", "0.3",
                      "--no-processing"}),
                 dir_ / "doomed.out", dir_ / "doomed.err");
  auto bandsFinished = [&] {
    int n = 0;
    for (const json& e : events(doomed))
      n += e.value("type", "") == "STEP_FINISHED" && e.value("step_kind", "") == "band";
    return n;
  };
  // The last capture left the tile under the tube and the lens capped: this one asks for both to be undone
  // before its DSLR shot and its first band.
  std::set<std::string> doomed_acked;
  std::vector<std::string> doomed_actions;
  ASSERT_TRUE(waitFor(
      [&] {
        ackNewPrompts(doomed, doomed_acked, doomed_actions);
        return bandsFinished() >= 1;
      },
      20s))
      << doomed.out() << doomed.err();
  EXPECT_THAT(doomed_actions, ::testing::ElementsAre("remove_white_tile", "uncap_lens"));
  camera_->kill();
  const auto killed = std::chrono::steady_clock::now();
  EXPECT_NE(doomed.wait(30s), 0);
  const double fail_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  RecordProperty("fail_after_kill_s", fmt::format("{:.2f}", fail_s));
  // Seconds, not a hang and not the ~12 s Aravis takes to let go of the dead connection: the frame timeout
  // (0.3 s exposure + 1 s margin), then the one or two GVCP operations that meet the dead camera before the
  // driver calls it lost (the trigger or the register probe, the stop after a damaged frame: 2.5 s each,
  // and each may first wait out the heartbeat thread's own read on the device's I/O lock), then the reopen
  // gives up after close_timeout_ms (0.5 s). 3.1–6.6 s on an idle or loaded VM; 15.7 s was once seen in CI
  // with a processing test on both cores beside it.
  EXPECT_LT(fail_s, 20.0) << daemon_->err();
  const json last = events(doomed).back();
  EXPECT_EQ(last.value("state", ""), "failed") << last.dump();
  EXPECT_THAT(last.value("error", ""), HasSubstr("ccd (aravis)")) << last.dump();
  // mvhsictl says the code: the capture failed because the camera is not there.
  EXPECT_THAT(doomed.err(), HasSubstr("UNAVAILABLE: capture " + last.value("capture_id", "")));
  EXPECT_THAT(doomed.err(), HasSubstr("ccd is disconnected and could not be reopened"));
  const std::string doomed_id = last.value("capture_id", "");
  const json dm = manifest(doomed_id);
  EXPECT_EQ(dm["state"], "failed");
  const std::set<std::string> kept = verifiedFiles(dm);
  EXPECT_TRUE(kept.count("spectral/band_00_520nm.tiff")) << dm.dump();
  EXPECT_TRUE(waitFor([&] { return device("ccd").value("connection", "") == "CONNECTION_STATE_LOST"; }, 10s))
      << device("ccd").dump();

  // The camera comes back: the device manager reconnects it and the next capture completes.
  ASSERT_TRUE(camera_->start());
  const auto restarted = std::chrono::steady_clock::now();
  ASSERT_TRUE(waitFor([&] { return connected("ccd"); }, 40s)) << device("ccd").dump();
  RecordProperty(
      "reconnect_s",
      fmt::format("{:.2f}",
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - restarted).count()));
  const Result again = mvhsictl({"capture", "--wavelengths", "540", "--no-processing"});
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 60s);
}

}  // namespace
}  // namespace mvhsi::testing
