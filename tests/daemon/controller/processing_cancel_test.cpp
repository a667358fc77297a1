// SPDX-License-Identifier: Apache-2.0
// Cancelling a capture's processing in the capture controller (the CancelProcessing RPC without gRPC): a
// queued job is dropped, a running one is stopped, both end "cancelled" in the catalogue and as the last
// event of their streams, nothing of the cancelled run is published, the raw capture is untouched and the
// capture can be processed again; a cancel that has nothing to cancel says why.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <future>

#include "core/base/sha256.h"
#include "tests/daemon/daemon_fixture.h"

namespace mvhsi::daemon {
namespace {

using testing::EventLog;
using ::testing::HasSubstr;
using Type = DaemonEvent::Type;
namespace fs = std::filesystem;

struct Cancelled {
  Status status;
  ProcessingState previous = ProcessingState::None, final_state = ProcessingState::None;
  std::string error;
};

class ProcessingCancelTest : public testing::DaemonFixture {
 protected:
  // fake_processor.sh hang-once: a capture's first processing hangs until it is stopped, the next completes.
  void SetUp() override { SetUpDaemon("hang-once"); }

  // A subject capture whose processing follows; returns once the capture itself has finished.
  std::string startProcessed(EventLog& log) {
    uint64_t token = 0;
    auto id = controller_->start(request({540}), false, log.callback(), &token);
    EXPECT_TRUE(id.ok()) << id.status();
    EXPECT_TRUE(log.waitFor(Type::CaptureFinished));
    tokens_.push_back(token);
    return id.ok() ? *id : "";
  }
  // Cancels and waits (at most a minute) for the processing to have ended.
  Cancelled cancel(const std::string& id, const std::string& reason = "") {
    auto done = std::make_shared<std::promise<Cancelled>>();
    const Status st = controller_->cancelProcessing(
        id, reason, [done](ProcessingState previous, ProcessingState final_state, const std::string& error) {
          done->set_value({OkStatus(), previous, final_state, error});
        });
    if (!st.ok()) return refused(st);
    auto f = done->get_future();
    if (f.wait_for(std::chrono::seconds(60)) != std::future_status::ready)
      return refused(absl::DeadlineExceededError("the cancel never ended"));
    return f.get();
  }
  static Cancelled refused(Status st) {
    Cancelled c;
    c.status = std::move(st);
    return c;
  }
  ProcessingState catalogued(const std::string& id) {
    auto row = catalogue_->get(id);
    return row.ok() && row->has_value() ? (**row).processing_state : ProcessingState::None;
  }
  void TearDown() override {
    for (uint64_t t : tokens_) controller_->events().unsubscribe(t);
    DaemonFixture::TearDown();
  }
  std::vector<uint64_t> tokens_;
};

TEST_F(ProcessingCancelTest, QueuedJobIsDroppedAndRunningJobIsStoppedBothEndCancelled) {
  EventLog a_log, b_log;
  const std::string a = startProcessed(a_log);
  ASSERT_TRUE(a_log.waitFor(Type::ProcessingProgress));  // a's processing runs (and hangs)
  const std::string b = startProcessed(b_log);           // b waits behind it
  ASSERT_EQ(controller_->status().processing_queued, 1);

  const Cancelled queued = cancel(b, "wrong subject");
  ASSERT_TRUE(queued.status.ok()) << queued.status;
  EXPECT_EQ(queued.previous, ProcessingState::Queued);
  EXPECT_EQ(queued.final_state, ProcessingState::Cancelled);
  EXPECT_EQ(queued.error, "cancelled by the operator: wrong subject");
  EXPECT_EQ(catalogued(b), ProcessingState::Cancelled);
  EXPECT_EQ(b_log.count(Type::ProcessingStarted), 0);
  EXPECT_EQ(b_log.events().back().type, Type::ProcessingFinished);
  EXPECT_EQ(b_log.events().back().state, "cancelled");
  EXPECT_EQ(controller_->status().processing_queued, 0);

  const Cancelled running = cancel(a);
  ASSERT_TRUE(running.status.ok()) << running.status;
  EXPECT_EQ(running.previous, ProcessingState::Running);
  EXPECT_EQ(running.final_state, ProcessingState::Cancelled);
  EXPECT_EQ(running.error, "cancelled by the operator");
  EXPECT_EQ(catalogued(a), ProcessingState::Cancelled);
  const DaemonEvent last = a_log.events().back();
  EXPECT_EQ(last.type, Type::ProcessingFinished);
  EXPECT_EQ(last.state, "cancelled");
  EXPECT_EQ(last.code, absl::StatusCode::kAborted);
  EXPECT_EQ(controller_->status().processing_capture_id, "");
  for (const char* partial : {"processed", "processed.partial", "processed.failed"})
    EXPECT_FALSE(fs::exists(store_->captureDir(a) / partial)) << partial;
  const auto m = store_->readManifest(a);
  ASSERT_TRUE(m.ok());
  for (const FileEntry& f : m->files)
    EXPECT_EQ(sha256File(store_->captureDir(a) / f.path).value(), f.sha256) << f.path;

  // Nothing left to cancel: the refusal names the capture and its state.
  const Cancelled again = cancel(a);
  EXPECT_EQ(again.status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(again.status), HasSubstr(a));
  EXPECT_THAT(messageOf(again.status), HasSubstr("its processing is cancelled"));

  // A later ProcessCapture of the cancelled capture completes.
  EventLog rerun;
  uint64_t token = 0;
  ASSERT_TRUE(controller_->process(a, rerun.callback(), &token).ok());
  ASSERT_TRUE(rerun.waitFor(Type::ProcessingFinished));
  controller_->events().unsubscribe(token);
  EXPECT_EQ(rerun.events().back().state, "complete");
  EXPECT_EQ(catalogued(a), ProcessingState::Complete);
  EXPECT_TRUE(fs::exists(store_->captureDir(a) / "processed" / "bands.txt"));

  // After a restart the cancelled capture's processing still ends cancelled for a watcher.
  makeController();
  auto final_events = controller_->watch(b, true, {}, &token);
  ASSERT_TRUE(final_events.ok());
  ASSERT_EQ(final_events->size(), 2u);
  EXPECT_EQ(final_events->back().state, "cancelled");
  EXPECT_EQ(final_events->back().code, absl::StatusCode::kAborted);
  EXPECT_EQ(final_events->back().error, "cancelled by the operator: wrong subject");
}

// A protocol run's cancel goes the same way and ends "cancelled" with the run's reason.
TEST_F(ProcessingCancelTest, ARunsCancelEndsItsCapturesProcessingCancelled) {
  EventLog log;
  const std::string id = startProcessed(log);
  ASSERT_TRUE(log.waitFor(Type::ProcessingProgress));
  controller_->cancelProcessing(std::vector<std::string>{id}, "the run r1 was aborted");
  ASSERT_TRUE(log.waitFor(Type::ProcessingFinished));
  EXPECT_EQ(log.events().back().state, "cancelled");
  EXPECT_EQ(log.events().back().error, "cancelled: the run r1 was aborted");
  EXPECT_EQ(catalogued(id), ProcessingState::Cancelled);
}

TEST_F(ProcessingCancelTest, NothingToCancelIsRefusedWithTheRightCode) {
  EXPECT_EQ(cancel("../etc").status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(cancel("20260101T000000Z-abcdef").status.code(), absl::StatusCode::kNotFound);
  const std::string skipped = capture(request({540}), /*skip_processing=*/true);
  const Cancelled c = cancel(skipped);
  EXPECT_EQ(c.status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(c.status), HasSubstr("capture " + skipped + " has no processing queued or running"));
  EXPECT_THAT(messageOf(c.status), HasSubstr("skipped"));
  EXPECT_EQ(cancel(skipped, std::string(300, 'x')).status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(catalogued(skipped), ProcessingState::Skipped);
}

}  // namespace
}  // namespace mvhsi::daemon
