// SPDX-License-Identifier: Apache-2.0
#include "daemon/processing/processing_runner.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spdlog/sinks/null_sink.h>

#include <fstream>
#include <thread>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/capture/processed_files.h"
#include "daemon/storage/capture_store.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

fs::path script() {
  const char* src = std::getenv("MVHSI_SOURCE_DIR");
  return fs::path(src ? src : MVHSI_TEST_SOURCE_DIR) / "tests/daemon/processing/fake_processor.sh";
}

class ProcessingRunnerTest : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    store_ = std::make_unique<CaptureStore>(dir_);
    ASSERT_TRUE(store_->init().ok());
    ASSERT_TRUE(store_->createCapture(kId).ok());
    auto f = store_->writeTiff(kId, "spectral/band_00_520nm.tiff", cv::Mat(16, 16, CV_16UC1, cv::Scalar(9)),
                               "band", {});
    ASSERT_TRUE(f.ok());
    job_ = ProcessingJob{kId, store_->captureDir(kId), dir_, {*f}};
  }
  // `cancel_at`: a user's cancel is requested when the command reports this progress stage.
  ProcessingOutcome run(const std::string& mode, double timeout_s = 20, const std::string& cancel_at = "") {
    ProcessingConfig c;
    c.command = {script().string(), mode, "{capture_dir}", "{out_dir}"};
    c.timeout_s = timeout_s;
    c.kill_grace_s = 0.2;
    ProcessingRunner runner(
        c, std::make_shared<spdlog::logger>("t", std::make_shared<spdlog::sinks::null_sink_mt>()));
    return runner.run(
        job_,
        [&](const ProcessingProgress& p) {
          progress_.push_back(p);
          if (!cancel_at.empty() && p.stage == cancel_at) {
            // hang mode wrote its grandchild's pid before this line; the directory goes with the cancel.
            if (auto pid = readFile(dir("processed.partial") / "child.pid"); pid.ok())
              grandchild_ = std::stoi(*pid);
            cancel_.request_stop();
          }
        },
        stop_.get_token(), cancel_.get_token());
  }
  fs::path dir(const char* name) { return store_->captureDir(kId) / name; }

  const std::string kId = "20260101T120000Z-00000a";
  std::unique_ptr<CaptureStore> store_;
  ProcessingJob job_;
  std::vector<ProcessingProgress> progress_;
  std::stop_source stop_, cancel_;
  pid_t grandchild_ = 0;
};

// Whether `pid` runs (exists and is not a zombie). SIGKILL is delivered asynchronously and an orphan may
// linger as a zombie until init reaps it, so callers wait for this to turn false.
bool running(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] != 'Z' &&
         line[close + 2] != 'X';
}

bool stopsRunning(pid_t pid) {
  for (int i = 0; i < 250 && running(pid); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return !running(pid);
}

TEST_F(ProcessingRunnerTest, SuccessfulRunBecomesProcessedAndItsProgressIsReported) {
  const ProcessingOutcome o = run("ok");
  EXPECT_EQ(o.state, ProcessingState::Complete) << o.error;
  EXPECT_EQ(o.exit_code, 0);
  ASSERT_EQ(progress_.size(), 3u);
  EXPECT_EQ(progress_[0].stage, "reconstruct");
  EXPECT_DOUBLE_EQ(progress_[0].fraction, 0.25);
  EXPECT_EQ(progress_[0].message, "matching views");
  EXPECT_DOUBLE_EQ(progress_[2].fraction, 1.0);
  EXPECT_EQ(*readFile(dir("processed") / "bands.txt"), "band_00_520nm.tiff\n");
  EXPECT_TRUE(fs::exists(dir("processed") / "processing.log"));
  EXPECT_THAT(*readFile(dir("processed") / "processing.log"), HasSubstr("plain log line on stdout"));
  EXPECT_FALSE(fs::exists(dir("processed.partial")));
}

// A complete run records every file it left, its log and results.json included, with size and checksum.
TEST_F(ProcessingRunnerTest, CompleteRunRecordsItsFilesOnce) {
  ASSERT_EQ(run("ok").state, ProcessingState::Complete);
  auto index = capture::readProcessedFiles(dir("processed"));
  ASSERT_TRUE(index.ok()) << index.status();
  std::vector<std::string> paths;
  for (const FileEntry& f : index->files) {
    paths.push_back(f.path);
    EXPECT_EQ(f.sha256, sha256File(dir("processed") / f.path).value()) << f.path;
    EXPECT_EQ(f.bytes, fs::file_size(dir("processed") / f.path)) << f.path;
  }
  EXPECT_THAT(paths, ::testing::ElementsAre("bands.txt", "processing.log", "results.json"));
  EXPECT_EQ(run("fail").state, ProcessingState::Failed);
  EXPECT_FALSE(fs::exists(dir("processed.failed") / capture::kProcessedFilesFile));
}

// A run that fails (exit status, crash, tampering with raw data) leaves processed.failed/, never processed/,
// and its error says why.
struct FailedRun {
  const char* name;
  const char* mode;  // of fake_processor.sh
  int exit_code;     // -1: killed
  int signal;
  std::vector<std::string> error_says;
  absl::StatusCode code;  // what the capture's processing stream ends with
};

class FailedProcessingRun : public ProcessingRunnerTest, public ::testing::WithParamInterface<FailedRun> {};

TEST_P(FailedProcessingRun, LeavesNoProcessedDirectoryAndSaysWhy) {
  const FailedRun& f = GetParam();
  const ProcessingOutcome o = run(f.mode);
  EXPECT_EQ(o.state, ProcessingState::Failed);
  EXPECT_EQ(o.exit_code, f.exit_code);
  EXPECT_EQ(o.signal, f.signal);
  for (const std::string& s : f.error_says) EXPECT_THAT(o.error, HasSubstr(s));
  EXPECT_EQ(o.code, f.code);
  EXPECT_FALSE(fs::exists(dir("processed")));
  EXPECT_TRUE(fs::exists(dir("processed.failed") / "processing.log"));
}

INSTANTIATE_TEST_SUITE_P(
    ProcessingRunnerTest, FailedProcessingRun,
    ::testing::Values(
        FailedRun{"Failure",
                  "fail",
                  3,
                  0,
                  {"exited with status 3", "fuse: calibration file missing"},
                  absl::StatusCode::kInternal},
        FailedRun{"FailureThatSaysWhy",
                  "fail-coded",
                  1,
                  0,
                  {"exited with status 1", "no rig calibration at /nowhere/rig.yml"},
                  absl::StatusCode::kNotFound},
        FailedRun{"Crash", "crash", -1, SIGSEGV, {"killed by signal 11"}, absl::StatusCode::kInternal},
        FailedRun{"AlteringARawFrame",
                  "tamper",
                  0,
                  0,
                  {"altered the raw file spectral/band_00_520nm.tiff"},
                  absl::StatusCode::kDataLoss}),
    [](const ::testing::TestParamInfo<FailedRun>& p) { return p.param.name; });

TEST_F(ProcessingRunnerTest, TimeoutKillsTheWholeProcessGroup) {
  const ProcessingOutcome o = run("hang", 0.5);
  EXPECT_EQ(o.state, ProcessingState::Failed);
  EXPECT_THAT(o.error, HasSubstr("timed out after"));
  EXPECT_EQ(o.code, absl::StatusCode::kDeadlineExceeded);
  auto pid_text = readFile(dir("processed.failed") / "child.pid");
  ASSERT_TRUE(pid_text.ok());
  const pid_t child = std::stoi(*pid_text);
  // The grandchild (`sleep 60 &`) went down with its group: nothing is left running.
  EXPECT_TRUE(stopsRunning(child));
}

TEST_F(ProcessingRunnerTest, DaemonShutdownInterruptsProcessing) {
  stop_.request_stop();
  const ProcessingOutcome o = run("hang");
  EXPECT_EQ(o.state, ProcessingState::Interrupted);
  EXPECT_THAT(o.error, HasSubstr("shutting down"));
}

// A user's cancel stops the command's whole process group; the run ends cancelled (not failed), publishes
// nothing (no processed.partial/ or processed.failed/ is left, an earlier processed/ stays as it was) and
// the raw capture is untouched.
TEST_F(ProcessingRunnerTest, CancelStopsTheProcessGroupAndPublishesNothing) {
  ASSERT_EQ(run("ok").state, ProcessingState::Complete);
  const std::string earlier = *readFile(dir("processed") / "bands.txt");
  const std::string raw_sha = job_.raw_files.at(0).sha256;
  const ProcessingOutcome o = run("hang", 20, "waiting");
  EXPECT_EQ(o.state, ProcessingState::Cancelled) << o.error;
  EXPECT_EQ(o.error, "processing cancelled");
  ASSERT_GT(grandchild_, 0);
  EXPECT_TRUE(stopsRunning(grandchild_));
  EXPECT_FALSE(fs::exists(dir("processed.partial")));
  EXPECT_FALSE(fs::exists(dir("processed.failed")));
  EXPECT_EQ(*readFile(dir("processed") / "bands.txt"), earlier);
  EXPECT_EQ(sha256File(dir("spectral/band_00_520nm.tiff")).value(), raw_sha);
}

// When the daemon stops and a cancel was asked for too, the run ends as the user asked (cancelled).
TEST_F(ProcessingRunnerTest, ACancelWinsOverAShutdownAskedForToo) {
  cancel_.request_stop();
  stop_.request_stop();
  EXPECT_EQ(run("hang").state, ProcessingState::Cancelled);
}

TEST_F(ProcessingRunnerTest, MissingProgramSaysWhatWasSearched) {
  auto p = ProcessingRunner::resolveProgram("mvhsi-no-such-tool");
  EXPECT_EQ(p.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(p.status()), HasSubstr("set processing.command"));
  EXPECT_TRUE(ProcessingRunner::resolveProgram("sh").ok());
}

TEST(ProcessingExpandTest, PlaceholdersIncludingTheRigAreReplaced) {
  ProcessingConfig config;
  config.command = {"mvhsi",     "fuse",  "{capture_dir}", "--out",
                    "{out_dir}", "--rig", "{rig}",         "id={capture_id}"};
  config.rig = "/etc/mvhsi/rig.yml";
  ProcessingRunner runner(
      config, std::make_shared<spdlog::logger>("t", std::make_shared<spdlog::sinks::null_sink_mt>()));
  ProcessingJob job;
  job.capture_id = "c42";
  job.capture_dir = "/data/captures/c42";
  EXPECT_EQ(runner.expand(job, "/data/captures/c42/processed.partial"),
            (std::vector<std::string>{"mvhsi", "fuse", "/data/captures/c42", "--out",
                                      "/data/captures/c42/processed.partial", "--rig", "/etc/mvhsi/rig.yml",
                                      "id=c42"}));
}

TEST(ProgressLineTest, OnlyJsonObjectsAreProgress) {
  EXPECT_FALSE(parseProgressLine("reconstructing").has_value());
  EXPECT_FALSE(parseProgressLine("{not json").has_value());
  auto p = parseProgressLine(R"({"progress": 1.7, "stage": "x"})");
  ASSERT_TRUE(p.has_value());
  EXPECT_DOUBLE_EQ(p->fraction, 1.0);  // clamped
}

}  // namespace
}  // namespace mvhsi::daemon
