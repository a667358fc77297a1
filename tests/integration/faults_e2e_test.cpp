// SPDX-License-Identifier: Apache-2.0
// Faults against the real mvhsid on the simulated rig, driven by the real mvhsictl: kill -9 at every point of
// a capture's event stream, SIGTERM while processing runs, a cancelled processing, a device that stops
// answering, a corrupt frame.
// After each: the daemon is up (or restarts cleanly on the same data root), the catalogue lists exactly the
// capture directories with their manifests' states, every frame a client was told is written is on disk with
// the checksum it was told, and the client got an error that says what happened.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "tests/integration/mvhsid_test.h"

namespace mvhsi::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

// Small frames, short device delays, three bands: a capture is four steps (the DSLR shot, fetched after the
// sweep, and three bands) in about a second.
std::string rigConfig(const std::string& processing_mode) {
  return fmt::format(R"(
rig: {{name: faults-rig}}
simulation: {{renderer: synthetic, seed: 3}}
devices:
  dslr: {{backend: sim, width: 536, height: 356, transfer_ms: 100, shutter_lag_ms: 20}}
  ccd: {{backend: sim, width: 336, height: 256, readout_ms: 30}}
  lctf: {{backend: sim, settle_ms: 20}}
  lamp: {{backend: sim, switching_ms: 20}}
  ol490: {{backend: sim, switching_ms: 20}}
  trigger: {{backend: sim}}
sequencer: {{wavelengths_nm: [520, 560, 600], exposure_s: 0.15, frame_timeout_margin_s: 0.5}}
storage: {{reserve_mb: 1}}
processing: {{command: ["{}", "{}", "{{capture_dir}}", "{{out_dir}}"], timeout_s: 30}}
)",
                     MVHSI_TEST_SOURCE_DIR "/tests/daemon/processing/fake_processor.sh", processing_mode);
}

// Whether `pid` runs (exists and is not a zombie waiting for init to reap it).
bool alive(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] != 'Z' &&
         line[close + 2] != 'X';
}

// "STEP_STARTED 2": an event's type and step, what the kill loop waits for.
std::string pointOf(const json& e) {
  const std::string type = e.value("type", "");
  return type.rfind("STEP_", 0) == 0 ? type + " " + std::to_string(e.value("step", 0)) : type;
}

class FaultsE2eTest : public MvhsidTest {
 protected:
  FaultsE2eTest() : MvhsidTest("mvhsi-faults-") {}
  void startDaemon(const std::string& processing_mode = "ok") { startDaemonWith(rigConfig(processing_mode)); }
  std::unique_ptr<Process> startCapture(const std::string& name, std::vector<std::string> extra = {}) {
    std::vector<std::string> args{"--json", "capture", "--no-processing"};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<Process>(ctl(args), dir_ / (name + ".out"), dir_ / (name + ".err"));
  }
  json manifestOnDisk(const std::string& id) {
    auto text = readFile(data_ / "captures" / id / "manifest.json");
    EXPECT_TRUE(text.ok()) << id;
    return text.ok() ? json::parse(*text) : json::object();
  }

  // The catalogue (mvhsictl list) names exactly the capture directories, each with its manifest's state; no
  // directory holds a temporary of an atomic write.
  void expectCatalogueMatchesDirectories() {
    Result list = mvhsictl({"--json", "list"});
    ASSERT_EQ(list.code, 0) << list.err;
    std::map<std::string, std::string> listed;
    const json captures = json::parse(list.out)["captures"];
    for (const auto& c : captures) listed[c["id"]] = c["state"];
    std::map<std::string, std::string> on_disk;
    for (const auto& e : fs::directory_iterator(data_ / "captures")) {
      if (!e.is_directory()) continue;
      const std::string id = e.path().filename().string();
      on_disk[id] = manifestOnDisk(id).value("state", "");
      for (const auto& f : fs::recursive_directory_iterator(e.path()))
        EXPECT_FALSE(isAtomicWriteTemporary(f.path())) << f.path();
    }
    EXPECT_EQ(listed, on_disk);
  }
  // Every file the manifest lists (and every frame recovered after a crash) is on disk with its checksum.
  void expectManifestChecksumsHold(const std::string& id) {
    const json m = manifestOnDisk(id);
    for (const char* key : {"files", "recovered_files"}) {
      for (const auto& f : m.value(key, json::array())) {
        const std::string rel = f["path"];
        EXPECT_FALSE(f.value("corrupt", false)) << id << "/" << rel;
        auto sha = sha256File(data_ / "captures" / id / rel);
        ASSERT_TRUE(sha.ok()) << id << "/" << rel << " is listed but missing";
        EXPECT_EQ(*sha, f["sha256"].get<std::string>()) << id << "/" << rel;
      }
    }
  }
  // Every frame a STEP_FINISHED event reported is on disk with the checksum the event gave.
  void expectReportedFramesIntact(const std::string& id, const std::vector<json>& ev) {
    for (const json& e : ev) {
      if (e.value("type", "") != "STEP_FINISHED") continue;
      const std::string rel = e["file"]["path"];
      auto sha = sha256File(data_ / "captures" / id / rel);
      ASSERT_TRUE(sha.ok()) << rel << " was reported written but is missing";
      EXPECT_EQ(*sha, e["file"]["sha256"].get<std::string>()) << rel;
    }
  }
};

// The daemon is killed (SIGKILL, no chance to clean up) right after each event of a capture in turn: after
// STARTED, while each step is exposed (STEP_STARTED k) and right after each frame is written (STEP_FINISHED
// k). The points come from an uninterrupted capture's own event stream, so every step of the plan is hit.
TEST_F(FaultsE2eTest, KillDashNineAtEveryStepOfACaptureThenARestartRecoversIt) {
  startDaemon();
  auto reference = startCapture("reference");
  ASSERT_EQ(reference->wait(std::chrono::seconds(30)), 0) << reference->err();
  std::vector<std::string> points;
  for (const json& e : events(*reference))
    if (e.value("type", "") != "CAPTURE_FINISHED") points.push_back(pointOf(e));
  ASSERT_EQ(std::count(points.begin(), points.end(), "STARTED"), 1);
  ASSERT_EQ(std::count_if(points.begin(), points.end(),
                          [](const std::string& p) { return p.rfind("STEP_FINISHED", 0) == 0; }),
            4);  // DSLR + 3 bands

  int interrupted = 0;
  for (size_t k = 0; k < points.size(); ++k) {
    SCOPED_TRACE("kill -9 after " + points[k]);
    auto capture = startCapture(fmt::format("capture{}", k));
    ASSERT_TRUE(waitFor(
        [&] {
          const auto ev = events(*capture);
          return std::any_of(ev.begin(), ev.end(), [&](const json& e) { return pointOf(e) == points[k]; });
        },
        std::chrono::seconds(20)))
        << capture->err();
    daemon_->signal(SIGKILL);
    ASSERT_EQ(daemon_->wait(std::chrono::seconds(5)), 128 + SIGKILL);
    const auto client_exit = capture->wait(std::chrono::seconds(10));
    const auto ev = events(*capture);
    const std::string id = ev.front()["capture_id"];
    const bool finished = ev.back().value("type", "") == "CAPTURE_FINISHED";
    // The stream broke: the client does not report the capture as a success it did not see.
    if (!finished) {
      EXPECT_TRUE(client_exit.has_value() && *client_exit != 0) << capture->out();
    }
    const std::string state_at_kill = manifestOnDisk(id).value("state", "");
    // Up to the last step's start a step is still exposing when the kill lands (150 ms); after the last
    // band's frame and the DSLR's the final manifest is a moment away and may be written first.
    if (k + 2 < points.size()) {
      EXPECT_EQ(state_at_kill, "in_progress");
    }

    startDaemon();  // restart on the same data root
    const json m = manifestOnDisk(id);
    if (state_at_kill == "in_progress") {
      ++interrupted;
      EXPECT_EQ(m["state"], "incomplete");
      EXPECT_THAT(m["error"].get<std::string>(), HasSubstr("interrupted"));
    } else {
      EXPECT_EQ(m["state"], state_at_kill);  // the kill came after the final manifest
    }
    expectReportedFramesIntact(id, ev);
    expectManifestChecksumsHold(id);
    expectCatalogueMatchesDirectories();
  }
  EXPECT_GE(interrupted, int(points.size()) - 2);

  // The rig works after all that.
  auto again = startCapture("again");
  EXPECT_EQ(again->wait(std::chrono::seconds(30)), 0) << again->err();
  EXPECT_EQ(events(*again).back().value("state", ""), "complete");
  expectCatalogueMatchesDirectories();
}

// SIGTERM while the post-capture processing runs: the daemon stops the processing (its whole process group)
// and exits 0; the processing is recorded as interrupted, the raw capture is untouched and no partial result
// stays; after a restart the processing can be run again and completes.
TEST_F(FaultsE2eTest, SigtermDuringProcessingInterruptsItCleanlyAndItCanBeRunAgain) {
  startDaemon("hang");
  Process capture(ctl({"--json", "capture", "--wavelengths", "520", "--wait"}), dir_ / "capture.out",
                  dir_ / "capture.err");
  ASSERT_TRUE(waitFor(
      [&] {
        const auto ev = events(capture);
        return std::any_of(ev.begin(), ev.end(),
                           [](const json& e) { return e.value("type", "") == "PROCESSING_PROGRESS"; });
      },
      std::chrono::seconds(20)))
      << capture.err();
  const std::string id = events(capture).front()["capture_id"];
  const fs::path child_pid_file = data_ / "captures" / id / "processed.partial" / "child.pid";
  ASSERT_TRUE(waitFor([&] { return fs::exists(child_pid_file); }, std::chrono::seconds(5)));
  const pid_t grandchild = std::stoi(slurp(child_pid_file));

  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait(std::chrono::seconds(15)), 0) << daemon_->err();
  const auto client_exit = capture.wait(std::chrono::seconds(10));
  ASSERT_TRUE(client_exit.has_value());
  EXPECT_NE(*client_exit, 0);  // not reported as processed
  const auto ev = events(capture);
  EXPECT_EQ(ev.back().value("type", ""), "PROCESSING_FINISHED");
  EXPECT_EQ(ev.back().value("state", ""), "interrupted");
  EXPECT_THAT(ev.back().value("error", ""), HasSubstr("shutting down"));
  // The processing's whole process group went with it.
  EXPECT_TRUE(waitFor([&] { return !alive(grandchild); }, std::chrono::seconds(5)));

  startDaemon("ok");
  Result show = mvhsictl({"--json", "show", id});
  ASSERT_EQ(show.code, 0) << show.err;
  const json c = json::parse(show.out);
  EXPECT_EQ(c["summary"]["state"], "complete");  // the raw capture was done before processing began
  EXPECT_EQ(c["summary"]["processing_state"], "interrupted");
  expectManifestChecksumsHold(id);
  EXPECT_FALSE(fs::exists(data_ / "captures" / id / "processed"));
  EXPECT_FALSE(fs::exists(data_ / "captures" / id / "processed.partial"));
  expectCatalogueMatchesDirectories();

  Result again = mvhsictl({"process", id});
  EXPECT_EQ(again.code, 0) << again.err;
  Result after = mvhsictl({"--json", "show", id});
  EXPECT_EQ(json::parse(after.out)["summary"]["processing_state"], "complete");
  EXPECT_TRUE(fs::exists(data_ / "captures" / id / "processed" / "bands.txt"));
  expectManifestChecksumsHold(id);
}

// A client cancels a capture's running processing (mvhsictl process --cancel): the processing's whole
// process group is stopped, the capture's stream ends with PROCESSING_FINISHED cancelled, the capture shows
// processing "cancelled", nothing of that run is kept, the raw capture is untouched, and the same daemon
// processes the capture again to the end. (fake_processor.sh hang-once: the first run hangs, the next is ok.)
TEST_F(FaultsE2eTest, CancelledProcessingEndsCancelledAndTheCaptureCanBeProcessedAgain) {
  startDaemon("hang-once");
  Process capture(ctl({"--json", "capture", "--wavelengths", "520", "--wait"}), dir_ / "capture.out",
                  dir_ / "capture.err");
  ASSERT_TRUE(waitFor(
      [&] {
        const auto ev = events(capture);
        return std::any_of(ev.begin(), ev.end(),
                           [](const json& e) { return e.value("type", "") == "PROCESSING_PROGRESS"; });
      },
      std::chrono::seconds(20)))
      << capture.err();
  const std::string id = events(capture).front()["capture_id"];
  const fs::path child_pid_file = data_ / "captures" / id / "processed.partial" / "child.pid";
  ASSERT_TRUE(waitFor([&] { return fs::exists(child_pid_file); }, std::chrono::seconds(5)));
  const pid_t grandchild = std::stoi(slurp(child_pid_file));

  Result cancel = mvhsictl({"--json", "process", "--cancel", id, "--reason", "wrong site"});
  ASSERT_EQ(cancel.code, 0) << cancel.err;
  const json answer = json::parse(cancel.out);
  EXPECT_EQ(answer.value("previous_state", ""), "PROCESSING_STATE_RUNNING");
  EXPECT_EQ(answer.value("state", ""), "PROCESSING_STATE_CANCELLED");
  EXPECT_EQ(answer.value("error", ""), "cancelled by the operator: wrong site");
  const auto client_exit = capture.wait(std::chrono::seconds(10));
  ASSERT_TRUE(client_exit.has_value());
  EXPECT_NE(*client_exit, 0);  // not reported as processed
  const auto ev = events(capture);
  EXPECT_EQ(ev.back().value("type", ""), "PROCESSING_FINISHED");
  EXPECT_EQ(ev.back().value("state", ""), "cancelled");
  EXPECT_TRUE(waitFor([&] { return !alive(grandchild); }, std::chrono::seconds(5)));

  Result show = mvhsictl({"--json", "show", id});
  ASSERT_EQ(show.code, 0) << show.err;
  const json c = json::parse(show.out);
  EXPECT_EQ(c["summary"]["state"], "complete");
  EXPECT_EQ(c["summary"]["processing_state"], "cancelled");
  EXPECT_EQ(c["summary"]["processing_error"], "cancelled by the operator: wrong site");
  for (const char* d : {"processed", "processed.partial", "processed.failed"})
    EXPECT_FALSE(fs::exists(data_ / "captures" / id / d)) << d;
  expectManifestChecksumsHold(id);

  Result nothing = mvhsictl({"process", "--cancel", id});
  EXPECT_EQ(nothing.code, 1);
  EXPECT_THAT(nothing.err, HasSubstr("FAILED_PRECONDITION"));
  EXPECT_THAT(nothing.err, HasSubstr("its processing is cancelled"));

  Result again = mvhsictl({"process", id});
  EXPECT_EQ(again.code, 0) << again.err;
  Result after = mvhsictl({"--json", "show", id});
  EXPECT_EQ(json::parse(after.out)["summary"]["processing_state"], "complete");
  EXPECT_TRUE(fs::exists(data_ / "captures" / id / "processed" / "bands.txt"));
  expectManifestChecksumsHold(id);
  expectCatalogueMatchesDirectories();
}

// The CCD stops answering mid-sweep (every frame from the second on times out): the frame is taken again,
// then the capture fails with DEADLINE_EXCEEDED naming the device; the finished frames stay and the next
// capture runs once the camera answers again.
TEST_F(FaultsE2eTest, ADeviceTimeoutMidSweepFailsTheCaptureWithAClearErrorAndKeepsFinishedFrames) {
  startDaemon();
  ASSERT_EQ(mvhsictl({"set", "ccd", "sim_fault_after", "1"}).code, 0);
  ASSERT_EQ(mvhsictl({"set", "ccd", "sim_fault_repeat", "true"}).code, 0);
  ASSERT_EQ(mvhsictl({"set", "ccd", "sim_fault", "timeout"}).code, 0);
  auto capture = startCapture("capture");
  ASSERT_EQ(capture->wait(std::chrono::seconds(60)), 3) << capture->err();
  const auto ev = events(*capture);
  const std::string id = ev.front()["capture_id"];
  EXPECT_EQ(ev.back().value("state", ""), "failed");
  EXPECT_THAT(ev.back().value("error", ""), HasSubstr("ccd"));
  EXPECT_THAT(capture->err(), HasSubstr("DEADLINE_EXCEEDED"));
  const bool retried =
      std::any_of(ev.begin(), ev.end(), [](const json& e) { return e.value("type", "") == "RETRYING"; });
  EXPECT_TRUE(retried);
  expectReportedFramesIntact(id, ev);
  expectManifestChecksumsHold(id);
  EXPECT_EQ(manifestOnDisk(id)["state"], "failed");
  expectCatalogueMatchesDirectories();

  ASSERT_EQ(mvhsictl({"set", "ccd", "sim_fault", "none"}).code, 0);
  auto again = startCapture("again");
  EXPECT_EQ(again->wait(std::chrono::seconds(30)), 0) << again->err();
}

// One corrupt CCD frame is taken again and the capture completes; a camera that only delivers corrupt frames
// fails the capture with DATA_LOSS. Either way no corrupt frame is written.
TEST_F(FaultsE2eTest, ACorruptFrameIsTakenAgainAndOnlyGoodFramesAreWritten) {
  startDaemon();
  ASSERT_EQ(mvhsictl({"set", "ccd", "sim_fault_after", "1"}).code, 0);
  ASSERT_EQ(mvhsictl({"set", "ccd", "sim_fault", "bad_frame"}).code, 0);
  auto once = startCapture("once");
  ASSERT_EQ(once->wait(std::chrono::seconds(30)), 0) << once->err();
  auto ev = events(*once);
  EXPECT_EQ(ev.back().value("state", ""), "complete");
  EXPECT_TRUE(std::any_of(ev.begin(), ev.end(), [](const json& e) {
    return e.value("type", "") == "RETRYING" && e.value("message", "").find("corrupt") != std::string::npos;
  }));
  expectReportedFramesIntact(ev.front()["capture_id"], ev);
  expectManifestChecksumsHold(ev.front()["capture_id"]);

  ASSERT_EQ(mvhsictl({"set", "ccd", "sim_fault_repeat", "true"}).code, 0);
  ASSERT_EQ(mvhsictl({"set", "ccd", "sim_fault", "bad_frame"}).code, 0);
  auto always = startCapture("always");
  ASSERT_EQ(always->wait(std::chrono::seconds(30)), 3) << always->err();
  ev = events(*always);
  EXPECT_EQ(ev.back().value("state", ""), "failed");
  EXPECT_THAT(ev.back().value("error", ""), HasSubstr("corrupt"));
  EXPECT_THAT(always->err(), HasSubstr("DATA_LOSS"));
  expectReportedFramesIntact(ev.front()["capture_id"], ev);
  expectManifestChecksumsHold(ev.front()["capture_id"]);
  expectCatalogueMatchesDirectories();
}

}  // namespace
}  // namespace mvhsi::testing
