// SPDX-License-Identifier: Apache-2.0
// The capture controller's processing queue: the thread that runs one job at a time, and cancelling a job
// (CancelProcessing, or a protocol run ending first), queued or running.
#include <algorithm>

#include "daemon/controller/capture_controller.h"
#include "daemon/controller/capture_query.h"
#include "daemon/controller/request_checks.h"

namespace mvhsi::daemon {

using Type = DaemonEvent::Type;

DaemonEvent CaptureController::processingFinished(const std::string& id, ProcessingState state,
                                                  const std::string& error,
                                                  std::optional<absl::StatusCode> failure) const {
  DaemonEvent done;
  done.type = Type::ProcessingFinished;
  done.capture_id = id;
  done.state = std::string(toString(state));
  done.error = error;
  done.fraction = 1.0;
  done.time = formatUtc(clock_.wallNow());
  done.message = "processing " + done.state + (error.empty() ? "" : ": ") + error;
  done.code = state == ProcessingState::Complete ? absl::StatusCode::kOk
              : state == ProcessingState::Interrupted || state == ProcessingState::Cancelled
                  ? absl::StatusCode::kAborted
                  : failure.value_or(absl::StatusCode::kInternal);
  return done;
}

void CaptureController::processingThread(std::stop_token stop) {
  for (;;) {
    std::string id;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, stop, [&] { return !processing_queue_.empty(); });
      if (stop.stop_requested()) {
        for (const auto& queued : processing_queue_)
          (void)catalogue_.setProcessing(queued, ProcessingState::Interrupted,
                                         "the daemon stopped before processing started",
                                         formatUtc(clock_.wallNow()));
        return;
      }
      id = processing_queue_.front();
      processing_queue_.pop_front();
      processing_now_ = id;
      // From here a cancel of `id` reaches this job, even before its child has started.
      processing_cancel_ = std::stop_source();
      processing_cancel_error_.clear();
      status_.processing_capture_id = id;
      status_.processing_stage = "starting";
      status_.processing_fraction = 0;
      status_.processing_queued = int(processing_queue_.size());
    }
    finishJob(id, processJob(id, stop));
  }
}

ProcessingOutcome CaptureController::processJob(const std::string& id, std::stop_token shutdown) {
  ProcessingOutcome outcome;
  std::stop_token cancel;
  {
    std::lock_guard lock(mutex_);
    cancel = processing_cancel_.get_token();
  }
  if (cancel.stop_requested()) {
    outcome.state = ProcessingState::Cancelled;  // before it started: nothing to stop or remove
    return outcome;
  }
  auto m = store_.readManifest(id);
  if (!m.ok()) {
    outcome.state = ProcessingState::Failed;
    outcome.error = messageOf(m.status());
    return outcome;
  }
  (void)catalogue_.setProcessing(id, ProcessingState::Running, "", "");
  DaemonEvent started;
  started.type = Type::ProcessingStarted;
  started.capture_id = id;
  started.time = formatUtc(clock_.wallNow());
  started.message = "processing started";
  events_.publish(started);
  ProcessingJob job{id, store_.captureDir(id), store_.root(), m->files, regionsFor(*m)};
  const auto on_progress = [&](const ProcessingProgress& p) {
    DaemonEvent e;
    e.type = Type::ProcessingProgress;
    e.capture_id = id;
    e.stage = p.stage;
    e.fraction = std::max(0.0, p.fraction);
    e.message = p.message;
    e.time = formatUtc(clock_.wallNow());
    {
      std::lock_guard lock(mutex_);
      if (!p.stage.empty()) status_.processing_stage = p.stage;
      if (p.fraction >= 0) status_.processing_fraction = p.fraction;
    }
    events_.publish(e);
  };
  return runner_.run(job, on_progress, shutdown, cancel);
}

void CaptureController::finishJob(const std::string& id, ProcessingOutcome outcome) {
  std::vector<CancelDone> waiters;
  {
    std::lock_guard lock(mutex_);
    if (outcome.state == ProcessingState::Cancelled) outcome.error = processing_cancel_error_;
    waiters.swap(processing_cancel_waiters_);
  }
  const std::optional<absl::StatusCode> failure =
      outcome.state == ProcessingState::Failed ? std::optional(outcome.code) : std::nullopt;
  (void)catalogue_.setProcessing(id, outcome.state, outcome.error, formatUtc(clock_.wallNow()), failure);
  DaemonEvent done = processingFinished(id, outcome.state, outcome.error, failure);
  if (outcome.state == ProcessingState::Complete)
    done.message = fmt::format("processing complete ({:.1f} s)", outcome.duration_s);
  {
    std::lock_guard lock(mutex_);
    processing_now_.clear();
    status_.processing_capture_id.clear();
    status_.processing_stage.clear();
    status_.processing_fraction = 0;
    if (outcome.state != ProcessingState::Complete && outcome.state != ProcessingState::Cancelled)
      status_.last_error = "processing " + id + ": " + outcome.error;
    // Published under the lock, with the run already over: a client that reprocesses as soon as it sees
    // this event is not refused as "already being processed", and its new run cannot receive this event.
    events_.publish(done);
  }
  for (const CancelDone& w : waiters) w(ProcessingState::Running, outcome.state, outcome.error);
}

Status CaptureController::cancelProcessing(const std::string& id, const std::string& reason,
                                           CancelDone ended) {
  MVHSI_RETURN_IF_ERROR(checkCaptureId("id", id));
  MVHSI_RETURN_IF_ERROR(checkText("reason", reason, kReasonLimit));
  const std::string error =
      reason.empty() ? "cancelled by the operator" : "cancelled by the operator: " + reason;
  Status st = cancelJob(id, error, std::move(ended));
  if (st.ok()) log_->info("capture {}: processing {}", id, error);
  return st;
}

void CaptureController::cancelProcessing(const std::vector<std::string>& ids, const std::string& reason) {
  for (const std::string& id : ids) (void)cancelJob(id, "cancelled: " + reason, {});
}

Status CaptureController::cancelJob(const std::string& id, const std::string& error, CancelDone ended) {
  bool dropped = false;
  {
    std::lock_guard lock(mutex_);
    if (id == processing_now_) {
      if (!processing_cancel_.stop_requested())
        processing_cancel_error_ = error;  // the first cancel says why
      processing_cancel_.request_stop();   // the runner stops the child; finishJob reports the end
      if (ended) processing_cancel_waiters_.push_back(std::move(ended));
      return OkStatus();
    }
    auto it = std::find(processing_queue_.begin(), processing_queue_.end(), id);
    dropped = it != processing_queue_.end();
    if (dropped) {
      processing_queue_.erase(it);
      status_.processing_queued = int(processing_queue_.size());
      // Recorded and published before the lock is released: a ProcessCapture right after finds it ended.
      (void)catalogue_.setProcessing(id, ProcessingState::Cancelled, error, formatUtc(clock_.wallNow()));
      events_.publish(processingFinished(id, ProcessingState::Cancelled, error));
    }
  }
  if (dropped) {
    if (ended) ended(ProcessingState::Queued, ProcessingState::Cancelled, error);  // may answer an RPC
    return OkStatus();
  }
  // Neither queued nor running: say what it is.
  MVHSI_ASSIGN_OR_RETURN(Manifest m, readCaptureManifest(store_, id));
  auto row = catalogue_.get(id);
  const ProcessingState state =
      row.ok() && row->has_value() ? (**row).processing_state : ProcessingState::None;
  return absl::FailedPreconditionError(
      fmt::format("capture {} has no processing queued or running (its processing is {}); nothing to cancel",
                  m.capture_id, state == ProcessingState::None ? "none" : toString(state)));
}

}  // namespace mvhsi::daemon
