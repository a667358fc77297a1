// SPDX-License-Identifier: Apache-2.0
// The state of the active run, shared by the runner's API (protocol_runner.cpp) and the run's thread
// (run_execution.cpp, run_stage.cpp). Control fields and the live status are guarded by the runner's mutex_;
// the documents by docs_mutex (lock order: mutex_, then docs_mutex, then a subscriber's own lock).
#pragma once

#include <deque>
#include <map>
#include <set>

#include "daemon/protocol/protocol_runner.h"

namespace mvhsi::daemon::protocol {

// Requests from clients, handled by the run's thread at its safe points (mutex_).
struct RunRequests {
  bool pause = false, resume = false, stop = false, abort = false, shutdown = false;
  std::string pause_reason, pause_by, resume_by, stop_reason, stop_by, abort_reason, abort_by;
  bool acked = false;
  std::string ack_by, ack_via;
};

// The current stage's clock: stage time excludes the intervals it was held (pause, suspension in a
// resumable stage), so a stage's captures keep their cadence from its start (mutex_).
struct StageClock {
  Clock::TimePoint started{};
  Clock::Duration held{};
  std::optional<Clock::TimePoint> held_since;
  std::optional<double> length_s;  // a duration stage's length

  double elapsedS(Clock::TimePoint now) const {
    const Clock::Duration h = held + (held_since ? now - *held_since : Clock::Duration::zero());
    return std::chrono::duration<double>(now - started - h).count();
  }
  // The instant stage time reaches `t_s` (assuming no further hold).
  Clock::TimePoint at(double t_s) const {
    return started + held + std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double>(t_s));
  }
};

// What the run remembers of each capture until its processing result arrives.
struct CaptureRecord {
  uint64_t event_seq = 0;
  int seq_num = 0;
  std::string stage;
  double time_s = 0, stage_time_s = 0, protocol_time_s = 0;
};

// Where processing results go. Shared with the rig's callbacks, which may outlive the run: close() makes
// later results no-ops.
class ResultSink {
 public:
  using Handler = std::function<void(const ProcessingResult&)>;
  explicit ResultSink(Handler handler) : handler_(std::move(handler)) {}
  void deliver(const ProcessingResult& r) {
    std::lock_guard lock(mutex_);
    if (handler_) handler_(r);
  }
  void close() {
    std::lock_guard lock(mutex_);
    handler_ = nullptr;
  }

 private:
  std::mutex mutex_;
  Handler handler_;
};

struct ProtocolRunner::Active {
  std::string id;
  StartRequest request;
  std::unique_ptr<RunLog> log;
  Clock::TimePoint started{};

  // mutex_
  RunStatus status;
  RunRequests requests;
  std::stop_source wake;                       // requested on every request: sleeps end early
  std::stop_source abort_capture, after_step;  // the running capture: cut short / finish the step
  StageClock stage_clock;
  std::set<std::string> processing_pending;
  std::set<std::string> processing_cancelled_by_run;  // the others' cancels came from a client
  std::map<std::string, CaptureRecord> captures;
  std::map<std::string, ProcessingResult> early_results;  // arrived before the capture's event was written
  bool done = false;                                      // the thread has nothing left to do but return
  std::thread thread;
  std::shared_ptr<ResultSink> results;

  // docs_mutex
  std::mutex docs_mutex;
  std::vector<Document> docs;
  bool closed = false;  // the stop document is written: nothing follows it
  std::map<uint64_t, DocumentCallback> subscribers;

  // Appends a document and hands it to the subscribers. After the stop document it refuses
  // (FailedPrecondition), so the stop is always the last one.
  StatusOr<Document> write(const std::string& name, nlohmann::json body) {
    std::lock_guard lock(docs_mutex);
    if (closed) return absl::FailedPreconditionError(fmt::format("run {} has ended", id));
    MVHSI_ASSIGN_OR_RETURN(Document d, log->append(name, std::move(body)));
    docs.push_back(d);
    if (name == doc::kStop) closed = true;
    for (auto& [token, cb] : subscribers) cb(d);
    return d;
  }
};

}  // namespace mvhsi::daemon::protocol
