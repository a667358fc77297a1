// SPDX-License-Identifier: Apache-2.0
// Runs captures (one at a time, on their own thread) and their post-capture processing (a queue, one job at
// a time, overlapping the next capture), publishes their events, keeps the catalogue and the daemon status
// current, and stops cleanly: stopAfterStep() lets the running step finish (SIGTERM), abort() cuts it short.
#pragma once

#include <spdlog/logger.h>

#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "core/base/clock.h"
#include "daemon/config/daemon_config.h"
#include "daemon/controller/event_hub.h"
#include "daemon/controller/operator_prompts.h"
#include "daemon/devices/device_manager.h"
#include "daemon/preview/preview_hub.h"
#include "daemon/processing/processing_runner.h"
#include "daemon/sequencer/sequencer.h"
#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"

namespace mvhsi::daemon {

struct StatusSnapshot {
  std::string state = "idle";  // idle | capturing | stopping
  std::string capture_id;
  int step = 0, total_steps = 0;
  std::string step_message;
  std::string processing_capture_id, processing_stage;
  double processing_fraction = 0;
  int processing_queued = 0;
  std::string last_capture_id, last_capture_state, last_error;
  int captures = 0;
  std::string run_id;  // the protocol run holding the rig
};

class CaptureController {
 public:
  CaptureController(DeviceManager& devices, CaptureStore& store, Catalogue& catalogue,
                    const DaemonConfig& config, Clock& clock, std::shared_ptr<spdlog::logger> logger,
                    PreviewHub* preview = nullptr, std::shared_ptr<DevicePrompter> device_prompter = nullptr);
  ~CaptureController();

  // Validates (errors come back here, before any capture exists), then starts the capture on its thread.
  // `subscriber` (optional) is registered before the first event is published; its token is returned in
  // *token. FailedPrecondition while another capture runs or the daemon stops.
  StatusOr<std::string> start(const CaptureRequest& request, bool skip_processing,
                              EventHub::Callback subscriber, uint64_t* token);
  // Follows capture `id`: subscribes `subscriber` to its events when the hub has them (token in *token,
  // returns no events); a capture that finished before this daemon started, or long ago, has no history:
  // its final events are returned instead, built from the manifest (and, with `include_processing`, the
  // catalogue's record of its processing), each ending as the capture really ended.
  StatusOr<std::vector<DaemonEvent>> watch(const std::string& id, bool include_processing,
                                           EventHub::Callback subscriber, uint64_t* token);
  // Aborts the running capture (id empty or equal to it). NotFound/FailedPrecondition otherwise.
  StatusOr<std::string> abort(const std::string& id, const std::string& reason);
  // Queues processing of a finished capture (ProcessCapture RPC); subscriber as for start().
  Status process(const std::string& id, EventHub::Callback subscriber, uint64_t* token);
  // FailedPrecondition while it is running or processing, or while other captures reference it (unless
  // force).
  Status deleteCapture(const std::string& id, bool force);

  // Properties and scenes change the rig under a capture: refused from the moment a capture is asked for
  // until it ended, except properties that are settable_while_busy (fault injection, cooling); a capture
  // asked for while one is being written waits for it.
  StatusOr<PropertySnapshot> setProperty(const std::string& role, const std::string& name,
                                         const std::optional<drivers::PropertyValue>& value,
                                         const std::string& text);
  // FailedPrecondition on a rig that is not simulated, or while a capture runs.
  Status loadScene(const std::string& scene, const std::map<std::string, std::string>& params);

  // A protocol run holds the rig (docs/protocols.md): from claimRig() to releaseRig() captures whose request
  // does not carry `run_id`, property writes (except settable_while_busy ones) and scene loads are refused
  // with FailedPrecondition naming `description`. FailedPrecondition while a capture runs or another run
  // holds the rig.
  Status claimRig(const std::string& run_id, const std::string& description);
  void releaseRig(const std::string& run_id);
  // Lets the running capture `id` finish its step, then ends it aborted (a run stopping with the daemon).
  Status stopAfterStep(const std::string& id, const std::string& reason);
  // The CancelProcessing RPC: drops the queued processing of capture `id` or stops its running one (the
  // child or the worker's job is killed, nothing of it is published); it ends "cancelled", error
  // "cancelled by the operator[: reason]", with a PROCESSING_FINISHED event and in the catalogue. `ended` is
  // called once with the state it had (Queued or Running), its final state (Cancelled, or what it ended as
  // if it finished first) and its recorded error: at once for a queued one, from the processing thread when
  // a running one has stopped (possibly before this returns). InvalidArgument for a malformed id or reason,
  // NotFound for an unknown capture, FailedPrecondition naming its processing state when none is queued or
  // running; `ended` is not called then.
  using CancelDone =
      std::function<void(ProcessingState previous, ProcessingState final_state, const std::string& error)>;
  Status cancelProcessing(const std::string& id, const std::string& reason, CancelDone ended);
  // The same for a protocol run's captures that are still queued or running (the others are left alone);
  // each ends "cancelled" with the error "cancelled: <reason>".
  void cancelProcessing(const std::vector<std::string>& ids, const std::string& reason);

  // SIGTERM: finish the running step, then stop; processing is interrupted. Blocks until both threads ended.
  void shutdown(const std::string& reason);
  // Second signal: cut the running step short too.
  void abortNow(const std::string& reason);

  // The operator did what the running capture asked (mvhsictl ack): `capture_id` empty = the running one,
  // `prompt_id` 0 = the one it waits for.
  StatusOr<OperatorPrompt> acknowledgePrompt(const std::string& capture_id, uint64_t prompt_id);

  StatusSnapshot status() const;
  EventHub& events() { return events_; }
  bool running() const;

 private:
  void captureThread(CapturePlan plan, bool skip_processing);
  void processingThread(std::stop_token stop);
  // One job of the processing thread: runs it unless it was cancelled meanwhile.
  ProcessingOutcome processJob(const std::string& id, std::stop_token shutdown);
  // Ends the job processingThread ran: catalogue, event, waiters of a cancel.
  void finishJob(const std::string& id, ProcessingOutcome outcome);
  // The cancel of one capture with `error` as its recorded error; see cancelProcessing().
  Status cancelJob(const std::string& id, const std::string& error, CancelDone ended);
  // PROCESSING_FINISHED; its code: OK, ABORTED (interrupted, cancelled) or, for a failure, `failure`
  // (INTERNAL when not known).
  DaemonEvent processingFinished(const std::string& id, ProcessingState state, const std::string& error,
                                 std::optional<absl::StatusCode> failure = std::nullopt) const;
  void onProgress(const ProgressEvent& ev);
  void onDeviceEvent(const DeviceEvent& ev);
  void publishDevicePrompt(const OperatorPrompt& prompt);
  std::string runningCapture() const;
  RigDevices rigDevicesWithOperator(const DeviceManager& devices);
  void publishFinal(const CaptureResult& r, bool processing_follows);
  bool wantsProcessing(const Manifest& m) const;
  // A property write or scene load that no capture may overlap: false while a capture holds the rig.
  bool beginReconfiguring();
  void endReconfiguring();
  // FailedPrecondition naming the run that holds the rig, unless `run_id` is that run; mutex_ held.
  Status checkRigHolder(const std::string& run_id, const char* what) const;
  std::filesystem::path regionsFor(const capture::Manifest& m) const;

  DeviceManager& devices_;
  CaptureStore& store_;
  Catalogue& catalogue_;
  DaemonConfig config_;
  Clock& clock_;
  std::shared_ptr<spdlog::logger> log_;
  PreviewHub* preview_;
  std::shared_ptr<DevicePrompter> device_prompter_;  // the rig's backends ask the operator through it
  std::shared_ptr<OperatorPrompts> prompts_;         // the device prompter's, or the controller's own
  Sequencer sequencer_;
  ProcessingRunner runner_;
  EventHub events_;

  mutable std::mutex mutex_;
  std::condition_variable_any cv_;
  StatusSnapshot status_;
  bool stopping_ = false;
  std::unique_ptr<CaptureControl> control_;  // of the running capture
  std::thread capture_thread_;
  bool capture_running_ = false;
  bool starting_ = false;  // a start() is planning (outside the lock)
  int reconfiguring_ = 0;  // property writes and scene loads under way (start() waits for them)
  std::deque<std::string> processing_queue_;
  std::string processing_now_;
  // The running job's cancel (a new source per job), the error it is to record and who waits for its end.
  std::stop_source processing_cancel_;
  std::string processing_cancel_error_;
  std::vector<CancelDone> processing_cancel_waiters_;
  std::string rig_holder_, rig_holder_description_;  // the protocol run that holds the rig
  std::jthread processing_thread_;
};

}  // namespace mvhsi::daemon
