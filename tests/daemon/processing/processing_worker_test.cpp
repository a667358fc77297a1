// SPDX-License-Identifier: Apache-2.0
// The processing runner's warm worker (fake_worker.sh stands in for `mvhsi fuse --serve`): consecutive
// captures go to one process; a crash, a hang or a failure report fails only its capture, and a worker that
// died is replaced before the next one.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>

#include "core/base/atomic_file.h"
#include "daemon/processing/processing_runner.h"
#include "daemon/storage/capture_store.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

fs::path workerScript() {
  const char* src = std::getenv("MVHSI_SOURCE_DIR");
  return fs::path(src ? src : MVHSI_TEST_SOURCE_DIR) / "tests/daemon/processing/fake_worker.sh";
}

class ProcessingWorkerTest : public testing::TempDirTest {
 protected:
  void SetUp() override {
    TempDirTest::SetUp();
    store_ = std::make_unique<CaptureStore>(dir_);
    ASSERT_TRUE(store_->init().ok());
    ProcessingConfig c;
    c.command = {"/bin/false"};  // never used while the worker runs
    c.worker_command = {workerScript().string()};
    c.timeout_s = 3;
    c.kill_grace_s = 0.2;
    runner_ = std::make_unique<ProcessingRunner>(
        c, std::make_shared<spdlog::logger>("t", std::make_shared<spdlog::sinks::null_sink_mt>()));
  }
  // A new capture whose job the fake worker handles as `mode`.
  // `cancel`: a user's cancel is requested at the job's first progress line (the worker is then busy).
  ProcessingOutcome process(const std::string& id, const std::string& mode, bool cancel = false) {
    EXPECT_TRUE(store_->createCapture(id).ok());
    const fs::path dir = store_->captureDir(id);
    EXPECT_TRUE(writeFileAtomic(dir / "worker_mode", mode + "\n").ok());
    progress_.clear();
    std::stop_source cancel_source;
    return runner_->run(
        ProcessingJob{id, dir, dir_, {}},
        [&](const ProcessingProgress& p) {
          progress_.push_back(p);
          if (cancel) cancel_source.request_stop();
        },
        {}, cancel_source.get_token());
  }
  std::string workerPid(const std::string& id) {
    auto pid = readFile(store_->captureDir(id) / "processed" / "worker.pid");
    return pid.ok() ? *pid : "";
  }

  std::unique_ptr<CaptureStore> store_;
  std::unique_ptr<ProcessingRunner> runner_;
  std::vector<ProcessingProgress> progress_;
};

TEST_F(ProcessingWorkerTest, ConsecutiveCapturesRunInOneWorker) {
  const std::string a = "20260101T120000Z-00000a", b = "20260101T120001Z-00000b";
  ASSERT_EQ(process(a, "ok").state, ProcessingState::Complete);
  ASSERT_FALSE(progress_.empty());
  EXPECT_DOUBLE_EQ(progress_.front().fraction, 0.5);
  ASSERT_EQ(process(b, "ok").state, ProcessingState::Complete);
  EXPECT_FALSE(workerPid(a).empty());
  EXPECT_EQ(workerPid(a), workerPid(b));
  EXPECT_TRUE(fs::exists(store_->captureDir(b) / "processed" / "processing.log"));
}

TEST_F(ProcessingWorkerTest, ReportedFailureFailsTheCaptureAndTheWorkerGoesOn) {
  const std::string a = "20260101T120000Z-00000a", b = "20260101T120001Z-00000b",
                    c = "20260101T120002Z-00000c";
  ASSERT_EQ(process(a, "ok").state, ProcessingState::Complete);
  const ProcessingOutcome failed = process(b, "fail");
  EXPECT_EQ(failed.state, ProcessingState::Failed);
  EXPECT_THAT(failed.error, HasSubstr("no white reference"));
  EXPECT_EQ(failed.code, absl::StatusCode::kFailedPrecondition);  // the worker's own code
  EXPECT_TRUE(fs::exists(store_->captureDir(b) / "processed.failed"));
  ASSERT_EQ(process(c, "ok").state, ProcessingState::Complete);
  EXPECT_EQ(workerPid(a), workerPid(c));
}

TEST_F(ProcessingWorkerTest, CrashFailsOnlyItsCaptureAndTheWorkerIsReplaced) {
  const std::string a = "20260101T120000Z-00000a", b = "20260101T120001Z-00000b",
                    c = "20260101T120002Z-00000c";
  ASSERT_EQ(process(a, "ok").state, ProcessingState::Complete);
  const ProcessingOutcome crashed = process(b, "crash");
  EXPECT_EQ(crashed.state, ProcessingState::Failed);
  EXPECT_THAT(crashed.error, HasSubstr("crashed"));
  EXPECT_EQ(crashed.code, absl::StatusCode::kInternal);
  EXPECT_FALSE(fs::exists(store_->captureDir(b) / "processed"));
  ASSERT_EQ(process(c, "ok").state, ProcessingState::Complete);
  EXPECT_FALSE(workerPid(c).empty());
  EXPECT_NE(workerPid(a), workerPid(c));
}

TEST_F(ProcessingWorkerTest, HangTimesOutAndTheNextCaptureGetsANewWorker) {
  const std::string a = "20260101T120000Z-00000a", b = "20260101T120001Z-00000b";
  const ProcessingOutcome hung = process(a, "hang");
  EXPECT_EQ(hung.state, ProcessingState::Failed);
  EXPECT_THAT(hung.error, HasSubstr("timed out"));
  EXPECT_EQ(hung.code, absl::StatusCode::kDeadlineExceeded);
  ASSERT_EQ(process(b, "ok").state, ProcessingState::Complete);
}

// A cancelled job stops the worker (it cannot be told to drop a job half done) and a new one is started at
// once: the next capture is processed, by another process, and the cancelled capture keeps no output.
TEST_F(ProcessingWorkerTest, CancelledJobStopsTheWorkerAndTheNextCaptureGetsANewOne) {
  const std::string a = "20260101T120000Z-00000a", b = "20260101T120001Z-00000b",
                    c = "20260101T120002Z-00000c";
  ASSERT_EQ(process(a, "ok").state, ProcessingState::Complete);
  const ProcessingOutcome cancelled = process(b, "hang", true);
  EXPECT_EQ(cancelled.state, ProcessingState::Cancelled) << cancelled.error;
  EXPECT_FALSE(fs::exists(store_->captureDir(b) / "processed"));
  EXPECT_FALSE(fs::exists(store_->captureDir(b) / "processed.partial"));
  EXPECT_FALSE(fs::exists(store_->captureDir(b) / "processed.failed"));
  ASSERT_EQ(process(c, "ok").state, ProcessingState::Complete);
  EXPECT_FALSE(workerPid(c).empty());
  EXPECT_NE(workerPid(a), workerPid(c));
  // The cancelled worker is gone (stopped and reaped), not left running beside the new one.
  const std::string old_pid = workerPid(a).substr(0, workerPid(a).find('\n'));
  EXPECT_FALSE(fs::exists("/proc/" + old_pid)) << old_pid;
}

}  // namespace
}  // namespace mvhsi::daemon
