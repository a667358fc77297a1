// SPDX-License-Identifier: Apache-2.0
// End to end: the real mvhsid process on a loopback port with the simulated rig, driven by the real mvhsictl.
// Captures with verified checksums, processing, kill -9 mid-capture and restart, SIGTERM, errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "tests/integration/mvhsid_test.h"

namespace mvhsi::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

// Small simulated frames and short device delays keep each test to a few seconds; exposures are real.
std::string rigConfig(double exposure_s, const std::string& processing_mode) {
  return fmt::format(R"(
rig: {{name: integration-rig}}
simulation: {{renderer: synthetic, seed: 3}}
devices:
  dslr: {{backend: sim, width: 1072, height: 712, transfer_ms: 100, shutter_lag_ms: 20}}
  ccd: {{backend: sim, width: 672, height: 512, readout_ms: 30}}
  lctf: {{backend: sim, settle_ms: 20}}
  lamp: {{backend: sim, switching_ms: 20}}
  ol490: {{backend: sim, switching_ms: 20}}
  trigger: {{backend: sim}}
sequencer: {{wavelengths_nm: [520, 540, 560, 580, 600], exposure_s: {}}}
storage: {{reserve_mb: 1}}
processing: {{command: ["{}", "{}", "{{capture_dir}}", "{{out_dir}}"], timeout_s: 20}}
)",
                     exposure_s, MVHSI_TEST_SOURCE_DIR "/tests/daemon/processing/fake_processor.sh",
                     processing_mode);
}

class DaemonE2eTest : public MvhsidTest {
 protected:
  DaemonE2eTest() : MvhsidTest("mvhsi-e2e-") {}
  void startDaemon(const std::string& config) { startDaemonWith(config); }
  json showJson(const std::string& id) {
    Result r = mvhsictl({"--json", "show", id});
    EXPECT_EQ(r.code, 0) << r.err;
    return json::parse(r.out.empty() ? "{}" : r.out);
  }
  // Every listed file on disk has the manifest's checksum; returns how many.
  int verifyOnDisk(const std::string& id) {
    auto text = readFile(data_ / "captures" / id / "manifest.json");
    EXPECT_TRUE(text.ok());
    const json m = json::parse(*text);
    int n = 0;
    for (const auto& f : m["files"]) {
      auto sha = sha256File(data_ / "captures" / id / f["path"].get<std::string>());
      EXPECT_TRUE(sha.ok()) << f["path"];
      EXPECT_EQ(*sha, f["sha256"].get<std::string>()) << f["path"];
      ++n;
    }
    return n;
  }
  static int finishedSteps(const Process& p) {
    int n = 0;
    for (const auto& e : events(p)) n += e.value("type", "") == "STEP_FINISHED";
    return n;
  }
};

TEST_F(DaemonE2eTest, ReferenceAndSubjectCapturesWithProcessingAndVerifiedDownload) {
  startDaemon(rigConfig(0.05, "ok"));
  Result ref = mvhsictl({"capture", "--kind", "reference", "--wavelengths", "520,560", "--exposure", "0.1"});
  ASSERT_EQ(ref.code, 0) << ref.err;
  const std::string ref_id = ref.out.substr(0, ref.out.find('\n'));
  Result subj = mvhsictl({"capture", "--wavelengths", "520,560", "--exposure", "0.1", "--references", ref_id,
                          "--subject", "P-0042", "--notes", "left heel", "--wait"});
  ASSERT_EQ(subj.code, 0) << subj.err;
  const std::string id = subj.out.substr(0, subj.out.find('\n'));

  const json c = showJson(id);
  EXPECT_EQ(c["summary"]["state"], "complete");
  EXPECT_EQ(c["summary"]["subject_id"], "P-0042");
  EXPECT_EQ(c["summary"]["references_from"], ref_id);
  EXPECT_EQ(c["summary"]["processing_state"], "complete");
  const json manifest = json::parse(c["manifest_json"].get<std::string>());
  EXPECT_EQ(manifest["bands"][1]["white"], "reference/white_01_560nm.tiff");
  EXPECT_EQ(verifyOnDisk(id), 3);  // DSLR + 2 bands
  EXPECT_EQ(verifyOnDisk(ref_id), 4);
  bool has_result = false;
  for (const auto& f : c["files"]) has_result = has_result || f["path"] == "processed/bands.txt";
  EXPECT_TRUE(has_result);

  // Download over gRPC into another directory: the client verifies every checksum.
  Result fetch = mvhsictl({"fetch", id, (dir_ / "fetched").string()});
  EXPECT_EQ(fetch.code, 0) << fetch.err;
  EXPECT_THAT(fetch.out, HasSubstr("all checksums verified"));
  EXPECT_EQ(*sha256File(dir_ / "fetched" / id / "spectral/band_01_560nm.tiff"),
            *sha256File(data_ / "captures" / id / "spectral/band_01_560nm.tiff"));

  Result list = mvhsictl({"--json", "list"});
  ASSERT_EQ(list.code, 0);
  EXPECT_EQ(json::parse(list.out)["captures"].size(), 2u);
  Result st = mvhsictl({"--json", "status"});
  EXPECT_EQ(json::parse(st.out)["state"], "idle");

  // Deleting the reference while the subject capture uses it is refused; with --force it goes.
  Result del = mvhsictl({"delete", ref_id});
  EXPECT_EQ(del.code, 1);
  EXPECT_THAT(del.err, HasSubstr("FAILED_PRECONDITION"));
  EXPECT_EQ(mvhsictl({"delete", id}).code, 0);
  EXPECT_EQ(mvhsictl({"delete", ref_id}).code, 0);
  EXPECT_FALSE(fs::exists(data_ / "captures" / id));

  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait(std::chrono::seconds(10)), 0) << daemon_->err();
}

TEST_F(DaemonE2eTest, KillDashNineMidCaptureThenRestartMarksItIncompleteWithFinishedFramesIntact) {
  startDaemon(rigConfig(0.4, "ok"));
  Process capture(ctl({"--json", "capture", "--no-processing"}), dir_ / "capture.out", dir_ / "capture.err");
  // DSLR shot and the first band are written; the second band is being exposed.
  ASSERT_TRUE(waitFor([&] { return finishedSteps(capture) >= 2; }, std::chrono::seconds(20)))
      << capture.err();
  daemon_->signal(SIGKILL);
  ASSERT_EQ(daemon_->wait(std::chrono::seconds(5)), 128 + SIGKILL);
  const std::string id = events(capture).front()["capture_id"];
  const auto client_exit = capture.wait(std::chrono::seconds(10));
  EXPECT_TRUE(client_exit.has_value() && *client_exit != 0);  // the stream broke: not reported as a success

  auto before = readFile(data_ / "captures" / id / "manifest.json");
  ASSERT_TRUE(before.ok());
  EXPECT_EQ(json::parse(*before)["state"], "in_progress");

  startDaemon(rigConfig(0.4, "ok"));  // restart on the same data root
  const json c = showJson(id);
  EXPECT_EQ(c["summary"]["state"], "incomplete");
  EXPECT_THAT(c["summary"]["error"].get<std::string>(), HasSubstr("interrupted"));
  const int kept = verifyOnDisk(id);
  EXPECT_GE(kept, 2);  // at least what the client saw finished
  for (const auto& f : c["files"]) EXPECT_FALSE(f.value("corrupt", false)) << f["path"];
  for (auto& e : fs::recursive_directory_iterator(data_ / "captures" / id))
    EXPECT_FALSE(isAtomicWriteTemporary(e.path())) << e.path();
  Result list = mvhsictl({"--json", "list", "--state", "incomplete"});
  EXPECT_EQ(json::parse(list.out)["captures"].size(), 1u);
  // The rig works after the restart.
  Result again = mvhsictl({"capture", "--wavelengths", "540", "--no-processing"});
  EXPECT_EQ(again.code, 0) << again.err;
}

TEST_F(DaemonE2eTest, SigtermFinishesTheRunningStepAndExitsCleanly) {
  startDaemon(rigConfig(0.3, "ok"));
  Process capture(ctl({"--json", "capture", "--no-processing"}), dir_ / "capture.out", dir_ / "capture.err");
  ASSERT_TRUE(waitFor([&] { return finishedSteps(capture) >= 1; }, std::chrono::seconds(20)));
  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait(std::chrono::seconds(15)), 0) << daemon_->err();
  EXPECT_EQ(capture.wait(std::chrono::seconds(10)), 3);  // capture ended aborted
  const auto ev = events(capture);
  ASSERT_FALSE(ev.empty());
  EXPECT_EQ(ev.back()["type"], "CAPTURE_FINISHED");
  EXPECT_EQ(ev.back()["state"], "aborted");
  EXPECT_THAT(ev.back()["error"].get<std::string>(), HasSubstr("SIGTERM"));
  const std::string id = ev.front()["capture_id"];
  const json m = json::parse(*readFile(data_ / "captures" / id / "manifest.json"));
  EXPECT_EQ(m["state"], "aborted");
  // The step running when SIGTERM came was finished and kept.
  EXPECT_EQ(m["steps_done"].get<int>(), finishedSteps(capture));
  EXPECT_EQ(verifyOnDisk(id), m["steps_done"].get<int>());
}

// The camera vanishes mid-sweep and keeps vanishing: the step is taken again once after reopening it, then
// the capture fails; the device events are in the capture's stream, and the daemon reconnects the camera in
// the background once it answers again.
TEST_F(DaemonE2eTest, CameraVanishingMidSweepFailsTheCaptureAndKeepsFinishedFrames) {
  startDaemon(rigConfig(0.3, "ok"));
  Process capture(ctl({"--json", "capture", "--no-processing"}), dir_ / "capture.out", dir_ / "capture.err");
  ASSERT_TRUE(waitFor([&] { return finishedSteps(capture) >= 2; }, std::chrono::seconds(20)));
  // Fault injection through the public API while the capture runs (sim_fault* are settable while busy).
  EXPECT_EQ(mvhsictl({"set", "ccd", "sim_fault_repeat", "true"}).code, 0);
  EXPECT_EQ(mvhsictl({"set", "ccd", "sim_fault", "disconnect"}).code, 0);
  EXPECT_EQ(mvhsictl({"set", "ccd", "exposure_s", "0.2"}).code, 1);  // ordinary settings wait for the capture
  EXPECT_EQ(capture.wait(std::chrono::seconds(20)), 3);
  const auto ev = events(capture);
  EXPECT_EQ(ev.back()["state"], "failed");
  EXPECT_THAT(ev.back()["error"].get<std::string>(), HasSubstr("vanished"));
  EXPECT_THAT(capture.err(), HasSubstr("UNAVAILABLE"));
  const bool lost = std::any_of(ev.begin(), ev.end(), [](const json& e) {
    return e.value("type", "") == "DEVICE_CHANGED" && e["device"].value("role", "") == "ccd" &&
           e["device"].value("connection", "") == "CONNECTION_STATE_LOST";
  });
  EXPECT_TRUE(lost);
  const bool reopened = std::any_of(ev.begin(), ev.end(), [](const json& e) {
    return e.value("type", "") == "RETRYING" && e.value("message", "").find("reopened") != std::string::npos;
  });
  EXPECT_TRUE(reopened);
  const std::string id = ev.front()["capture_id"];
  EXPECT_GE(verifyOnDisk(id), 2);
  // The camera answers again: the daemon reconnects it by itself, and the next capture runs. Its retries back
  // off from 1 s, doubling to 30 s, so the reconnect comes within one back-off interval (≤ 30 s) of the fix.
  EXPECT_EQ(mvhsictl({"set", "ccd", "sim_fault", "none"}).code, 0);
  ASSERT_TRUE(waitFor(
      [&] {
        const Result d = mvhsictl({"--json", "devices"});
        return d.out.find("CONNECTION_STATE_LOST") == std::string::npos &&
               d.out.find("\"disconnected\"") == std::string::npos;
      },
      std::chrono::seconds(40)));
  Result again = mvhsictl({"capture", "--wavelengths", "520", "--no-processing"});
  EXPECT_EQ(again.code, 0) << again.err;
}

// A manual lamp (a real device: the operator switches it) asks through the daemon: the capture's events
// carry the prompt, the capture waits, and `mvhsictl ack` lets it go on.
TEST_F(DaemonE2eTest, AManualLampAsksTheOperatorAndMvhsictlAckLetsTheCaptureGoOn) {
  std::string config = rigConfig(0.05, "ok");
  auto replace = [&](const std::string& from, const std::string& to) {
    const size_t at = config.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    config.replace(at, from.size(), to);
  };
  replace("lamp: {backend: sim, switching_ms: 20}",
          "lamp: {backend: manual, name: the halogen lamp, warmup_ms: 0}");
  // The settle timeout is the devices', not the operator's: the ack below comes after it has passed.
  replace("exposure_s: 0.05}", "exposure_s: 0.05, settle_timeout_s: 1}");
  startDaemon(config);
  EXPECT_THAT(daemon_->out() + daemon_->err(),
              HasSubstr("not the light of devices.lamp (backend: manual, a real device)"));
  Result none = mvhsictl({"ack"});
  EXPECT_NE(none.code, 0);
  EXPECT_THAT(none.err, HasSubstr("nothing waits for the operator"));
  Process capture(ctl({"--json", "capture", "--wavelengths", "520,560", "--no-processing"}),
                  dir_ / "capture.out", dir_ / "capture.err");
  auto prompt = [&]() -> std::optional<json> {
    for (const json& e : events(capture))
      if (e.value("type", "") == "OPERATOR_PROMPT") return e;
    return std::nullopt;
  };
  ASSERT_TRUE(waitFor([&] { return prompt().has_value(); }, std::chrono::seconds(20))) << capture.err();
  const json p = *prompt();
  EXPECT_EQ(p.value("prompt_action", ""), "device:lamp");
  EXPECT_THAT(p.value("message", ""), HasSubstr("Switch the halogen lamp ON, then acknowledge."));
  EXPECT_EQ(finishedSteps(capture), 0);  // it waits for the operator
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(finishedSteps(capture), 0);
  Result ack = mvhsictl({"ack"});
  ASSERT_EQ(ack.code, 0) << ack.err;
  EXPECT_THAT(ack.out, HasSubstr("acknowledged: Switch the halogen lamp ON"));
  EXPECT_EQ(capture.wait(std::chrono::seconds(20)), 0) << capture.err();
  EXPECT_EQ(events(capture).back().value("state", ""), "complete");
  EXPECT_EQ(finishedSteps(capture), 3);
}

TEST_F(DaemonE2eTest, FailedProcessingIsRecordedAndLeavesTheRawCaptureAlone) {
  startDaemon(rigConfig(0.05, "fail"));
  Result r = mvhsictl({"capture", "--wavelengths", "520", "--wait"});
  EXPECT_EQ(r.code, 3) << r.err;
  const std::string id = r.out.substr(0, r.out.find('\n'));
  const json c = showJson(id);
  EXPECT_EQ(c["summary"]["state"], "complete");
  EXPECT_EQ(c["summary"]["processing_state"], "failed");
  EXPECT_THAT(c["summary"]["processing_error"].get<std::string>(), HasSubstr("calibration file missing"));
  EXPECT_EQ(verifyOnDisk(id), 2);
  EXPECT_FALSE(fs::exists(data_ / "captures" / id / "processed"));
}

// A pipeline that says why it failed (mvhsi fuse's done line names the code) ends the stream with that
// code, not INTERNAL, and so does a later WatchCapture, also after a restart (the catalogue keeps it).
TEST_F(DaemonE2eTest, AProcessingFailureEndsTheStreamWithThePipelinesOwnCode) {
  startDaemon(rigConfig(0.05, "fail-coded"));
  // --json: mvhsictl prints the code the stream ended with ("mvhsictl: NOT_FOUND: …").
  Result r = mvhsictl({"--json", "capture", "--wavelengths", "520", "--wait"});
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_THAT(r.err, HasSubstr("mvhsictl: NOT_FOUND: capture "));
  ASSERT_FALSE(r.out.empty());
  const std::string id = json::parse(r.out.substr(0, r.out.find('\n')))["capture_id"];
  startDaemon(rigConfig(0.05, "fail-coded"));  // restart on the same data root: no event history
  Result w = mvhsictl({"--json", "wait", id, "--processing"});
  EXPECT_EQ(w.code, 3) << w.err;
  EXPECT_THAT(w.err, HasSubstr("mvhsictl: NOT_FOUND: "));
}

TEST_F(DaemonE2eTest, ErrorsAreOneLineWithTheCodeAndANonZeroExit) {
  startDaemon(rigConfig(0.05, "ok"));
  Result r = mvhsictl({"capture", "--wavelengths", "380"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "mvhsictl: OUT_OF_RANGE: wavelength 380 nm is outside the LCTF's range [400, 720] nm\n");
  r = mvhsictl({"show", "20990101T000000Z-000000"});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("NOT_FOUND"));
  r = mvhsictl({"set", "lctf", "settle_ms", "-3"});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("OUT_OF_RANGE"));
  r = mvhsictl({"capture", "--mode", "uv"});
  EXPECT_EQ(r.code, 2);  // usage error
  r = run({MVHSICTL_PATH, "--server", "127.0.0.1:1", "--timeout", "2", "status"}, dir_);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("cannot reach mvhsid at 127.0.0.1:1"));
  // A bad config file: mvhsid refuses to start and says where.
  ASSERT_TRUE(writeFileAtomic(dir_ / "bad.yaml", "devices:\n  ccd: {backend: sim, readout_ms: -1}\n").ok());
  r = run({MVHSID_PATH, "--config", (dir_ / "bad.yaml").string(), "--listen", "127.0.0.1:0", "--data",
           (dir_ / "bad-data").string()},
          dir_, std::chrono::seconds(20));
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("bad.yaml:2: devices.ccd.readout_ms must be ≥ 0, got -1"));
}

// As a new user types them: the global options after the subcommand.
TEST_F(DaemonE2eTest, GlobalOptionsWorkAfterTheSubcommand) {
  startDaemon(rigConfig(0.05, "ok"));
  Result cap = mvhsictl({"capture", "--json", "--wavelengths", "540", "--no-processing"});
  ASSERT_EQ(cap.code, 0) << cap.err;
  std::vector<json> lines;
  std::stringstream ss(cap.out);
  for (std::string line; std::getline(ss, line);) lines.push_back(json::parse(line));
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front()["type"], "STARTED");
  EXPECT_EQ(lines.back()["type"], "CAPTURE_FINISHED");
  EXPECT_EQ(lines.back()["capture_state_enum"], "CAPTURE_STATE_COMPLETE");

  Result st = run({MVHSICTL_PATH, "status", "--json", "--server", server_, "--timeout", "20"}, dir_);
  ASSERT_EQ(st.code, 0) << st.err;
  const json status = json::parse(st.out);
  EXPECT_EQ(status["state"], "idle");
  EXPECT_EQ(status["state_enum"], "DAEMON_STATE_IDLE");
  EXPECT_EQ(status["last_capture_state_enum"], "CAPTURE_STATE_COMPLETE");

  Result show = run({MVHSICTL_PATH, "show", lines.back()["capture_id"], "--server", server_, "--json"}, dir_);
  ASSERT_EQ(show.code, 0) << show.err;
  const json summary = json::parse(show.out)["summary"];
  EXPECT_EQ(summary["state"], "complete");  // the v1 strings stay
  EXPECT_EQ(summary["kind_enum"], "CAPTURE_KIND_SUBJECT");
  EXPECT_EQ(summary["mode_enum"], "SPECTRAL_MODE_LCTF");
  EXPECT_EQ(summary["processing_state_enum"], "PROCESSING_STATE_SKIPPED");
}

TEST_F(DaemonE2eTest, PreviewSavesAFrameFromEachCamera) {
  startDaemon(rigConfig(0.05, "ok"));
  Result r = mvhsictl({"--json", "preview", "--out", (dir_ / "dslr.jpg").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["source"], "dslr");
  const std::string jpg = slurp(dir_ / "dslr.jpg");
  ASSERT_GT(jpg.size(), 100u);
  EXPECT_EQ(uint8_t(jpg[0]), 0xFF);  // JPEG SOI marker
  EXPECT_EQ(uint8_t(jpg[1]), 0xD8);
  r = mvhsictl({"--json", "preview", "--source", "ccd", "--out", (dir_ / "ccd.png").string()});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(slurp(dir_ / "ccd.png").substr(1, 3), "PNG");
  EXPECT_LE(json::parse(r.out)["width"].get<int>(), 640);
}

}  // namespace
}  // namespace mvhsi::testing
