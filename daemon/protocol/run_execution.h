// SPDX-License-Identifier: Apache-2.0
// The run's thread: the protocol's stages in order (run_execution.cpp), each stage's captures, safe points,
// pauses and suspensions (run_stage.cpp). Every decision is written as a document before it takes effect.
#pragma once

#include "daemon/protocol/run_active.h"
#include "daemon/protocol/suspenders.h"

namespace mvhsi::daemon::protocol {

class ProtocolRunner::Execution {
 public:
  Execution(ProtocolRunner& runner, Active& active);
  // The thread's body: always ends with the stop document (unless the disk refuses it).
  void run();
  // A capture's processing ended (the rig's thread).
  void onProcessed(const ProcessingResult& r);

 private:
  enum class Next { Continue, EndStage, EndRun };
  struct StageStats {
    int taken = 0, missed = 0, failed = 0, late = 0;
    double late_max_s = 0, late_sum_s = 0;
    std::vector<double> starts_s;  // stage time of each capture's start
    bool warned = false;
  };

  // run_execution.cpp: the run as a whole.
  void writeStart();
  void writeDescriptors();
  Next runStage(size_t index);
  Next awaitPrompt(const Stage& stage, size_t index);
  void finishProcessing();
  // Cancels the processing still pending when the run ends (`why`: "ended before their processing", "was
  // aborted"), with one `warning` document processing_cancelled naming them.
  void cancelPendingProcessing(const std::string& why);
  void writeStop();
  void end(const std::string& exit_status, const std::string& reason);  // the first ending wins
  StatusOr<Document> write(const char* name, nlohmann::json body);
  // write() for documents nothing refers back to (a failure is logged; the run goes on).
  void record(const char* name, nlohmann::json body);
  void setState(RunState state);
  // Scene time runs only while a subject stage's clock runs (simulated rigs).
  void runScene(bool running);

  // run_stage.cpp: one stage.
  Next subjectStage(const Stage& stage, size_t index, StageStats& stats);
  Next referenceStage(const Stage& stage, size_t index);
  Next safePoint(const Stage& stage, size_t index, bool probe);
  Next pauseHere(const Stage& stage, size_t index, std::unique_lock<std::mutex>& lock);
  Next suspend(const Stage& stage, size_t index, Suspender* suspender, const std::string& why);
  // Sleeps until `deadline`: Continue when it is reached, else the request that woke it (handled by the next
  // safe point: Continue too, with *woken set).
  void sleepUntil(Clock::TimePoint deadline, bool* woken);
  Next capture(const Stage& stage, size_t index, double planned_s, double late_s, StageStats& stats);
  Next handleFailure(const Stage& stage, size_t index, const CaptureOutcome& o);
  CaptureRequest requestFor(const Stage& stage) const;
  void holdStageClock(bool hold, bool hold_scene);
  nlohmann::json stageEnd(const Stage& stage, size_t index, const StageStats& stats,
                          const std::string& outcome);
  const Stage* nextSubjectStage(size_t index) const;
  std::string pendingRequest() const;  // mutex_ held: what a safe point must handle ("" = nothing)

  ProtocolRunner& runner_;
  Active& a_;
  RunRig& rig_;
  Clock& clock_;
  const Protocol& protocol_;
  bool ended_ = false;
  std::string exit_status_ = "success", reason_;
  std::string reference_id_;
  std::map<SuspenderKind, std::unique_ptr<Suspender>> suspenders_;
  int seq_num_ = 0;             // captures of the run so far
  double protocol_time_s_ = 0;  // stage time of the earlier subject stages
  int stages_done_ = 0, missed_total_ = 0;
  bool scene_running_ = true;
};

}  // namespace mvhsi::daemon::protocol
