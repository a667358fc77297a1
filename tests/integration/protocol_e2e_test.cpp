// SPDX-License-Identifier: Apache-2.0
// Protocol runs end to end: the real mvhsid on the simulated rig at a scaled clock, driven by the real
// mvhsictl. A whole protocol with full and cube-only stages (planned vs actual capture times), the rig held
// against other clients, pause/resume/abort over the wire, kill -9 mid-run and restart, the time scale
// refused on a rig with a real device. The stand-in processor gives full captures a small fused surface, so
// the report's 3-D part runs through the daemon's download API.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "tests/integration/mvhsid_test.h"
#include "tests/integration/processes.h"

namespace mvhsi::testing {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

constexpr double kTimeScale = 20;

// `lamp` is the lamp's device entry: a real (manual) lamp makes the rig not fully simulated.
std::string rigConfig(const std::string& lamp = "{backend: sim, switching_ms: 20}") {
  return fmt::format(R"(
rig: {{name: protocol-rig}}
simulation: {{renderer: synthetic, seed: 3}}
devices:
  dslr: {{backend: sim, width: 1072, height: 712, transfer_ms: 100, shutter_lag_ms: 20}}
  ccd: {{backend: sim, width: 672, height: 512, readout_ms: 30}}
  lctf: {{backend: sim, settle_ms: 20}}
  lamp: {}
  ol490: {{backend: sim, switching_ms: 20}}
  trigger: {{backend: sim}}
sequencer: {{wavelengths_nm: [520, 540, 560, 580, 600], exposure_s: 0.1}}
storage: {{reserve_mb: 1}}
processing: {{command: ["{}", "surface", "{{capture_dir}}", "{{out_dir}}"], timeout_s: 20}}
)",
                     lamp, MVHSI_TEST_SOURCE_DIR "/tests/daemon/processing/fake_processor.sh");
}

// The occlusion protocol's shape, shortened: 30 s baseline and 40 s occlusion every 10 s with the full
// 5-view shot, then 40 s of cube-only captures every 5 s.
constexpr const char* kProtocol = R"(schema: mvhsi.protocol/1
name: short-occlusion
defaults: {wavelengths_nm: [520, 560, 600], exposure_s: 0.1, mode: lctf, content: full}
simulation: {scene: test_pattern}
stages:
  - {name: references, kind: reference, prompt: Place the white tile.}
  - {name: baseline, duration_s: 30, cadence_s: 10, prompt: Fingers in the field.}
  - {name: occlusion, duration_s: 40, cadence_s: 10, resumable: false, prompt: Inflate the cuff.}
  - {name: reperfusion, duration_s: 40, cadence_s: 5, capture: {content: cube}, resumable: false,
     prompt: Release the cuff.}
)";

class ProtocolE2eTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("mvhsi-proto-e2e-" + std::string(info->name()) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    data_ = dir_ / "data";
    ASSERT_TRUE(writeFileAtomic(dir_ / "short.yaml", kProtocol).ok());
  }
  void TearDown() override {
    daemon_.reset();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  void startDaemon(double time_scale = kTimeScale) {
    ASSERT_TRUE(writeFileAtomic(dir_ / "rig.yaml", rigConfig()).ok());
    fs::remove(dir_ / "port");
    daemon_ = std::make_unique<Process>(
        std::vector<std::string>{MVHSID_PATH, "--config", (dir_ / "rig.yaml").string(), "--listen",
                                 "127.0.0.1:0", "--data", data_.string(), "--port-file",
                                 (dir_ / "port").string(), "--time-scale", fmt::format("{}", time_scale)},
        dir_ / "mvhsid.out", dir_ / "mvhsid.err");
    ASSERT_TRUE(
        waitFor([&] { return fs::exists(dir_ / "port") || !daemon_->running(); }, std::chrono::seconds(20)))
        << daemon_->err();
    ASSERT_TRUE(daemon_->running()) << daemon_->err();
    server_ = "127.0.0.1:" + std::to_string(std::stoi(*readFile(dir_ / "port")));
  }
  std::vector<std::string> ctl(std::vector<std::string> args) {
    args.insert(args.begin(), {MVHSICTL_PATH, "--server", server_, "--timeout", "20"});
    return args;
  }
  Result mvhsictl(std::vector<std::string> args) {
    return run(ctl(std::move(args)), dir_, std::chrono::seconds(80));
  }
  json runInfo(const std::string& id) {
    Result r = mvhsictl({"--json", "protocol", "show", id});
    EXPECT_EQ(r.code, 0) << r.err;
    return json::parse(r.out.empty() ? "{}" : r.out);
  }
  std::string waitForPrompt(const std::string& id, const std::string& stage) {
    std::string text;
    EXPECT_TRUE(waitFor(
        [&] {
          const json r = runInfo(id);
          if (!r.contains("prompt") || r["prompt"].value("stage", "") != stage) return false;
          text = r["prompt"].value("text", "");
          return true;
        },
        std::chrono::seconds(30)))
        << "no prompt for " << stage;
    return text;
  }

  fs::path dir_, data_;
  std::string server_;
  std::unique_ptr<Process> daemon_;
};

// The closing figures of the issue come from this test's output: planned vs actual capture times for full
// and cube-only captures, and the wall time of the whole protocol at the scaled clock.
TEST_F(ProtocolE2eTest, WholeProtocolRunsAtAScaledClockWithItsCadenceKept) {
  startDaemon();
  const auto t0 = std::chrono::steady_clock::now();
  Result r = mvhsictl({"--json", "protocol", "run", (dir_ / "short.yaml").string(), "--subject", "SIM-1",
                       "--session", "S-7", "--ack-all"});
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  const auto docs = jsonLines(r.out);
  ASSERT_FALSE(docs.empty());
  EXPECT_EQ(docs.front()["name"], "start");
  EXPECT_EQ(docs.front()["doc"]["time_scale"], kTimeScale);
  EXPECT_EQ(docs.back()["name"], "stop");
  EXPECT_EQ(docs.back()["doc"]["exit_status"], "success");
  const std::string id = docs.front()["run_id"];
  std::map<std::string, std::vector<double>> late;
  std::map<std::string, double> duration;
  int events = 0, updates = 0;
  for (const json& d : docs) {
    if (d["name"] == "event") {
      ++events;
      EXPECT_EQ(d["doc"]["state"], "complete");
      late[d["doc"]["stage"]].push_back(d["doc"]["late_s"].get<double>());
      duration[d["doc"]["stage"]] =
          std::max(duration[d["doc"]["stage"]], d["doc"]["duration_s"].get<double>());
    }
    updates += d["name"] == "event_update";
  }
  EXPECT_EQ(events, 1 + 3 + 4 + 8);
  EXPECT_EQ(updates, events - 1);  // every subject capture was processed before the run ended
  for (const auto& [stage, l] : late) {
    const double worst = *std::max_element(l.begin(), l.end());
    std::printf("stage %-12s captures %zu  max late %.3f s  max capture %.2f s (scaled clock)\n",
                stage.c_str(), l.size(), worst, duration[stage]);
    EXPECT_LT(worst, stage == "reperfusion" ? 2.5 : 5.0) << stage;
  }
  std::printf("whole protocol (110 s of stage time + prompts) took %.1f s of wall time at %gx\n", wall_s,
              kTimeScale);
  // The captures are normal captures, tagged with the run and listed by it and by the session.
  Result list = mvhsictl({"--json", "list", "--run", id});
  ASSERT_EQ(list.code, 0) << list.err;
  const json captures = json::parse(list.out)["captures"];
  EXPECT_EQ(int(captures.size()), events);
  for (const json& c : captures) EXPECT_EQ(c["run_id"], id);
  Result session = mvhsictl({"--json", "list", "--session", "S-7"});
  EXPECT_EQ(int(json::parse(session.out)["captures"].size()), events);
  const json info = runInfo(id);
  EXPECT_EQ(info["state"], "RUN_STATE_STOPPED");
  EXPECT_EQ(info["exit_status"], "success");
  // The documents on disk are the ones streamed.
  Result fetched = mvhsictl({"protocol", "fetch", id, (dir_ / "fetched").string()});
  ASSERT_EQ(fetched.code, 0) << fetched.err;
  EXPECT_TRUE(fs::exists(dir_ / "fetched" / id / "protocol.yaml"));
  int on_disk = 0;
  for (const auto& e : fs::directory_iterator(dir_ / "fetched" / id / "documents"))
    on_disk += e.is_regular_file();
  EXPECT_EQ(on_disk, int(docs.size()));
  // The report: a self-contained page and the kinetics on the protocol's time axis.
  Result report = mvhsictl({"protocol", "report", id, "--out", (dir_ / "report").string()});
  ASSERT_EQ(report.code, 0) << report.err;
  EXPECT_THAT(report.out, HasSubstr((dir_ / "report" / "index.html").string()));
  const std::string html = *readFile(dir_ / "report" / "index.html");
  EXPECT_THAT(html, HasSubstr("<svg"));
  EXPECT_THAT(html, HasSubstr("reperfusion"));
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);  // nothing fetched from the network
  const json kinetics = json::parse(*readFile(dir_ / "report" / "kinetics.json"));
  EXPECT_EQ(kinetics["run_id"], id);
  EXPECT_EQ(kinetics["exit_status"], "success");
  EXPECT_NEAR(kinetics["phases"]["occlusion_start_s"].get<double>(), 30, 0.5);
  EXPECT_NEAR(kinetics["phases"]["release_s"].get<double>(), 70, 0.5);
  EXPECT_TRUE(fs::exists(dir_ / "report" / "sto2.svg"));
  // 3-D: the full captures of baseline and occlusion have a surface, the cube-only reperfusion ones none, so
  // two snapshots and the desaturation map (embedded and as files), kinetics of the patch's 9 vertices over
  // 3 + 4 surfaces.
  EXPECT_EQ(kinetics["vertices"]["captures"], 7);
  EXPECT_EQ(kinetics["vertices"]["count"], 9);
  EXPECT_NEAR(kinetics["vertices"]["baseline_sto2_pct"]["median"].get<double>(), 70, 1e-3);
  EXPECT_TRUE(fs::exists(dir_ / "report" / "snapshot_baseline.png"));
  EXPECT_TRUE(fs::exists(dir_ / "report" / "snapshot_end_of_occlusion.png"));
  EXPECT_FALSE(fs::exists(dir_ / "report" / "snapshot_peak_hyperaemia.png"));
  EXPECT_TRUE(fs::exists(dir_ / "report" / "snapshot_desaturation.png"));
  EXPECT_TRUE(fs::exists(dir_ / "report" / "vertex_kinetics.ply"));
  EXPECT_FALSE(fs::exists(dir_ / "report" / ".surfaces"));
  size_t embedded = 0;
  for (size_t p = html.find("src=\"data:image/png;base64,"); p != std::string::npos;
       p = html.find("src=\"data:image/png;base64,", p + 1))
    ++embedded;
  EXPECT_EQ(embedded, 3u);
}

TEST_F(ProtocolE2eTest, RunHoldsTheRigAgainstOtherClientsAndObeysPauseResumeAbort) {
  startDaemon();
  Result started = mvhsictl({"protocol", "run", (dir_ / "short.yaml").string(), "--subject", "SIM-2"});
  ASSERT_EQ(started.code, 0) << started.err;
  const std::string id = started.out.substr(0, started.out.find('\n'));
  EXPECT_THAT(waitForPrompt(id, "references"), HasSubstr("white tile"));
  // Another client cannot take the rig: captures, scenes and a second run are refused, naming the run.
  Result capture = mvhsictl({"capture", "--wavelengths", "520", "--no-processing"});
  EXPECT_EQ(capture.code, 1);
  EXPECT_THAT(capture.err, HasSubstr("FAILED_PRECONDITION"));
  EXPECT_THAT(capture.err, HasSubstr("protocol run " + id));
  Result scene = mvhsictl({"load-scene", "blank"});
  EXPECT_NE(scene.code, 0);
  EXPECT_THAT(scene.err, HasSubstr("protocol run " + id));
  Result second = mvhsictl({"protocol", "run", "occlusion", "--subject", "SIM-3", "--ack-all"});
  EXPECT_EQ(second.code, 1);
  EXPECT_THAT(second.err, HasSubstr(id));
  Result status = mvhsictl({"status"});
  EXPECT_THAT(status.out, HasSubstr("run       " + id + " holds the rig"));
  // Through the prompts into the baseline, pause it, resume it, then abort in the occlusion.
  ASSERT_EQ(mvhsictl({"protocol", "ack", id}).code, 0);
  waitForPrompt(id, "baseline");
  ASSERT_EQ(mvhsictl({"protocol", "ack"}).code, 0);
  ASSERT_EQ(mvhsictl({"protocol", "pause", "--reason", "subject coughed"}).code, 0);
  ASSERT_TRUE(waitFor([&] { return runInfo(id).value("state", "") == "RUN_STATE_PAUSED"; },
                      std::chrono::seconds(30)));
  Result resume = mvhsictl({"protocol", "resume", id});
  ASSERT_EQ(resume.code, 0) << resume.err;
  waitForPrompt(id, "occlusion");
  ASSERT_EQ(mvhsictl({"protocol", "ack", id}).code, 0);
  ASSERT_TRUE(waitFor(
      [&] { return runInfo(id).value("stage", "") == "occlusion" && !runInfo(id).contains("prompt"); },
      std::chrono::seconds(30)));
  Result abort = mvhsictl({"protocol", "abort", id, "--reason", "cuff failed"});
  ASSERT_EQ(abort.code, 0) << abort.err;
  Result watch = mvhsictl({"--json", "protocol", "watch", id});
  EXPECT_EQ(watch.code, 3);  // the run did not succeed
  const auto docs = jsonLines(watch.out);
  ASSERT_FALSE(docs.empty());
  EXPECT_EQ(docs.back()["doc"]["exit_status"], "abort");
  EXPECT_THAT(docs.back()["doc"]["reason"].get<std::string>(), HasSubstr("cuff failed"));
  int pauses = 0, resumes = 0;
  for (const json& d : docs) {
    pauses += d["name"] == "interruption" && d["doc"]["kind"] == "pause";
    resumes += d["name"] == "interruption" && d["doc"]["kind"] == "resume";
  }
  EXPECT_EQ(pauses, 1);
  EXPECT_EQ(resumes, 1);
  // The rig is free again.
  Result after = mvhsictl({"capture", "--wavelengths", "520", "--no-processing", "--wait"});
  EXPECT_EQ(after.code, 0) << after.err;
}

TEST_F(ProtocolE2eTest, KillDashNineMidRunThenRestartShowsTheRunFailedWithItsCapturesIntact) {
  startDaemon();
  Process running(
      ctl({"--json", "protocol", "run", (dir_ / "short.yaml").string(), "--subject", "SIM-4", "--ack-all"}),
      dir_ / "run.out", dir_ / "run.err");
  ASSERT_TRUE(waitFor(
      [&] {
        int n = 0;
        for (const json& d : jsonLines(running.out())) n += d["name"] == "event";
        return n >= 3;
      },
      std::chrono::seconds(60)))
      << running.err();
  const std::string id = jsonLines(running.out()).front()["run_id"];
  daemon_->signal(SIGKILL);
  ASSERT_TRUE(daemon_->wait(std::chrono::seconds(10)).has_value());
  running.wait(std::chrono::seconds(10));
  startDaemon();
  EXPECT_THAT(daemon_->err(), HasSubstr("protocol run " + id + " was interrupted"));
  const json info = runInfo(id);
  EXPECT_EQ(info["state"], "RUN_STATE_FAILED");
  EXPECT_THAT(info.value("reason", ""), HasSubstr("the daemon stopped during the run"));
  // Every capture the run finished is intact; the one it was taking is incomplete.
  Result list = mvhsictl({"--json", "list", "--run", id});
  ASSERT_EQ(list.code, 0) << list.err;
  int complete = 0;
  const json captures = json::parse(list.out)["captures"];
  for (const json& c : captures) {
    const std::string cid = c["id"];
    if (c["state"] != "complete") continue;
    ++complete;
    const json m = json::parse(*readFile(data_ / "captures" / cid / "manifest.json"));
    EXPECT_EQ(m["run"]["id"], id);
    for (const auto& f : m["files"])
      EXPECT_EQ(*sha256File(data_ / "captures" / cid / f["path"].get<std::string>()),
                f["sha256"].get<std::string>());
  }
  EXPECT_GE(complete, 3) << list.out;
  // The rig is no longer held.
  EXPECT_EQ(mvhsictl({"capture", "--wavelengths", "520", "--no-processing"}).code, 0);
}

TEST_F(ProtocolE2eTest, TimeScaleIsRefusedOnARigWithARealDevice) {
  ASSERT_TRUE(writeFileAtomic(dir_ / "rig.yaml", rigConfig("{backend: manual}")).ok());
  Result r = run({MVHSID_PATH, "--config", (dir_ / "rig.yaml").string(), "--listen", "127.0.0.1:0", "--data",
                  data_.string(), "--time-scale", "60"},
                 dir_, std::chrono::seconds(20));
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("time scale 60: refused, lamp is a real device (manual backend)"));
}

}  // namespace
}  // namespace mvhsi::testing
