// SPDX-License-Identifier: Apache-2.0
// Runs a protocol in the daemon, one run at a time, on its own thread (docs/protocols.md). The run owns the
// rig while it captures. State machine:
//
//   running ⇄ paused          pause is deferred to the next safe point (between captures); in a stage that is
//      ⇅                      not resumable it ends the run aborted, with that reason
//   suspended                 a suspender tripped (device lost, ambient light, motion); it resumes by itself
//      ↓                      when the condition clears (a resumable stage holds its clock meanwhile; a
//   finishing                 non-resumable one runs on and records the captures it missed)
//      ↓                      the captures are done, processing of the last ones is awaited
//   stopped | aborted | failed   exit_status success | abort | fail (stop = success after the current
//   capture)
//
// Every step is a document (run_documents.h), written before the step is reported to anyone.
#pragma once

#include <spdlog/logger.h>

#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/base/clock.h"
#include "daemon/protocol/protocol.h"
#include "daemon/protocol/run_documents.h"
#include "daemon/protocol/run_rig.h"

namespace mvhsi::daemon::protocol {

enum class RunState { Running, Paused, Suspended, Finishing, Stopped, Aborted, Failed };
std::string_view toString(RunState state);

struct RoiValue {
  std::string name;
  double sto2 = 0;       // mean, fraction 0–1
  double thb_uM_cm = 0;  // mean
};

struct PromptWaiting {
  uint64_t seq = 0;  // of its prompt document
  std::string stage;
  std::string text;
};

// The live state of a run, for clients' displays.
struct RunStatus {
  std::string run_id, protocol, subject_id, session_id, operator_name;
  RunState state = RunState::Running;
  bool pause_requested = false;
  std::string stage;
  int stage_index = -1, stages = 0;
  double stage_elapsed_s = 0;
  double stage_remaining_s = -1;  // < 0: not known (a count stage at fastest cadence)
  int captures = 0, captures_planned = 0;
  std::optional<PromptWaiting> prompt;
  std::string suspension;  // what tripped, while suspended
  std::string last_capture_id;
  std::vector<RoiValue> last_rois;  // of the latest processed capture
  int processing_pending = 0;
  double time_s = 0;                // run time
  std::string exit_status, reason;  // once ended
};

struct RunnerOptions {
  double time_scale = 1;  // recorded in the start document
  std::string software_version, software_git;
  double late_tolerance = 0.5;  // a slot's capture may start this fraction of the cadence late, else missed
};

struct StartRequest {
  Protocol protocol;
  std::string subject_id, session_id, operator_name, notes;
  bool ack_all = false;         // every prompt acknowledged by the daemon (simulated rigs only)
  std::string references_from;  // skip reference stages: this reference capture's frames apply
};

class ProtocolRunner {
 public:
  ProtocolRunner(RunRig& rig, const RunStore& store, Clock& clock, RunnerOptions options,
                 std::shared_ptr<spdlog::logger> logger);
  ~ProtocolRunner();
  ProtocolRunner(const ProtocolRunner&) = delete;
  ProtocolRunner& operator=(const ProtocolRunner&) = delete;

  // Starts a run: the start document is written and the rig claimed before it returns. FailedPrecondition
  // while another run is active (naming it), a capture holds the rig, or ack_all is asked on a rig with real
  // devices.
  StatusOr<std::string> start(StartRequest request);
  // `run_id` "" means the active run. NotFound/FailedPrecondition name what is wrong.
  Status pause(const std::string& run_id, const std::string& reason, const std::string& who);
  Status resume(const std::string& run_id, const std::string& who);
  Status stop(const std::string& run_id, const std::string& reason, const std::string& who);
  Status abort(const std::string& run_id, const std::string& reason, const std::string& who);
  // Acknowledges the waiting prompt (`prompt_seq` 0: whichever waits).
  Status acknowledge(const std::string& run_id, uint64_t prompt_seq, const std::string& who);

  // The active run (`run_id` "" or its id); nullopt when it is not active.
  std::optional<RunStatus> status(const std::string& run_id = "") const;
  std::string activeRunId() const;

  // Documents of the active (or just ended) run with seq ≥ from_seq: those written so far at once, then each
  // as it is written, under the runner's lock (`callback` must only queue); *token for unsubscribe (0 when
  // the run had ended: its stop was among those delivered). False when `run_id` is not that run (its
  // documents are all on disk: RunStore::read).
  using DocumentCallback = std::function<void(const Document&)>;
  bool subscribe(const std::string& run_id, uint64_t from_seq, DocumentCallback callback, uint64_t* token);
  void unsubscribe(uint64_t token);

  // SIGTERM: the running capture finishes its step, the run ends aborted with `reason`; blocks until done.
  void shutdown(const std::string& reason);
  const RunStore& store() const { return store_; }

 private:
  struct Active;
  class Execution;
  // Resolves run_id against the active run; mutex_ held.
  StatusOr<Active*> find(const std::string& run_id, const char* what) const;
  void wake(Active& a);  // mutex_ held
  void joinFinished();   // joins a run thread that ended

  RunRig& rig_;
  const RunStore& store_;
  Clock& clock_;
  RunnerOptions options_;
  std::shared_ptr<spdlog::logger> log_;

  mutable std::mutex mutex_;
  std::condition_variable_any cv_;
  std::unique_ptr<Active> active_;
  std::unique_ptr<Active> finished_;  // the last run, until its thread is joined
  bool shutting_down_ = false;
  uint64_t next_token_ = 1;
};

}  // namespace mvhsi::daemon::protocol
