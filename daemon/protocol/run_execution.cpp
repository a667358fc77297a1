// SPDX-License-Identifier: Apache-2.0
// The run as a whole: descriptors, the stages in order with their prompts, the wait for the last
// processing, the stop document.
#include "daemon/protocol/run_execution.h"

#include "daemon/protocol/processing_results.h"

namespace mvhsi::daemon::protocol {

using nlohmann::json;

ProtocolRunner::Execution::Execution(ProtocolRunner& runner, Active& active)
    : runner_(runner),
      a_(active),
      rig_(runner.rig_),
      clock_(runner.clock_),
      protocol_(active.request.protocol) {
  for (const Stage& s : protocol_.stages)
    for (SuspenderKind k : s.suspenders)
      if (!suspenders_.count(k)) suspenders_[k] = makeSuspender(k, protocol_.suspenders, rig_);
}

StatusOr<Document> ProtocolRunner::Execution::write(const char* name, json body) {
  auto d = a_.write(name, std::move(body));
  if (!d.ok())
    runner_.log_->error("run {}: cannot write its {} document: {}", a_.id, name, messageOf(d.status()));
  return d;
}

void ProtocolRunner::Execution::record(const char* name, json body) { (void)write(name, std::move(body)); }

void ProtocolRunner::Execution::end(const std::string& exit_status, const std::string& reason) {
  if (ended_) return;
  ended_ = true;
  exit_status_ = exit_status;
  reason_ = reason;
}

void ProtocolRunner::Execution::setState(RunState state) {
  std::lock_guard lock(runner_.mutex_);
  a_.status.state = state;
}

void ProtocolRunner::Execution::runScene(bool running) {
  if (!rig_.identity().simulated || running == scene_running_) return;
  rig_.holdSceneTime(!running);
  scene_running_ = running;
}

std::string ProtocolRunner::Execution::pendingRequest() const {
  const RunRequests& q = a_.requests;
  if (q.abort || q.shutdown) return "abort";
  if (q.stop) return "stop";
  if (q.pause) return "pause";
  return "";
}

const Stage* ProtocolRunner::Execution::nextSubjectStage(size_t index) const {
  for (size_t i = index + 1; i < protocol_.stages.size(); ++i)
    if (protocol_.stages[i].kind == StageKind::Subject) return &protocol_.stages[i];
  return nullptr;
}

void ProtocolRunner::Execution::writeDescriptors() {
  auto key = [](const char* dtype, const char* units, const char* doc) {
    json k = {{"dtype", dtype}, {"shape", json::array()}, {"source", "mvhsid"}, {"doc", doc}};
    if (*units) k["units"] = units;
    return k;
  };
  record(
      doc::kDescriptor,
      {{"name", "captures"},
       {"doc", "one event per capture the run took (or tried to take)"},
       {"data_keys",
        {{"capture_id", key("string", "", "the capture (mvhsictl show ID)")},
         {"stage", key("string", "", "the protocol stage")},
         {"time_s", key("number", "s", "run time at the capture's start")},
         {"stage_time_s", key("number", "s", "stage time at the capture's start (held intervals excluded)")},
         {"protocol_time_s", key("number", "s", "stage time plus the earlier subject stages' lengths")},
         {"planned_stage_time_s", key("number", "s", "the cadence slot it was taken for")},
         {"late_s", key("number", "s", "start after its slot")},
         {"duration_s", key("number", "s", "capture start to end")},
         {"scene_time_s", key("number", "s", "simulated rigs: the scene's time at the capture's start")},
         {"sweep_middle_offset_s",
          key("number", "s",
              "from the capture's start to the middle of its spectral sweep: the time its StO2 "
              "stands for")},
         {"state", key("string", "", "complete | aborted | failed")}}}});
  record(doc::kDescriptor,
         {{"name", "processed"},
          {"doc", "one event_update per processed capture: StO2 and tHb per region of interest"},
          {"data_keys",
           {{"rois", key("object", "", "per ROI: sto2_mean/median/sd (0–1), thb_mean_uM_cm, pixels")},
            {"surface", key("object", "", "3-D: per-vertex StO2 over the fused surface, when reconstructed")},
            {"processing", key("object", "", "state and error of the processing run")}}}});
}

ProtocolRunner::Execution::Next ProtocolRunner::Execution::awaitPrompt(const Stage& stage, size_t index) {
  if (stage.prompt.empty()) return Next::Continue;
  auto d = write(doc::kPrompt, {{"stage", stage.name}, {"stage_index", index}, {"text", stage.prompt}});
  if (!d.ok()) {
    end("fail", messageOf(d.status()));
    return Next::EndRun;
  }
  const Clock::TimePoint asked = clock_.now();
  std::unique_lock lock(runner_.mutex_);
  a_.status.prompt = PromptWaiting{d->seq, stage.name, stage.prompt};
  a_.requests.acked = false;
  if (a_.request.ack_all) {
    a_.requests.acked = true;
    a_.requests.ack_by = a_.request.operator_name;
    a_.requests.ack_via = "ack_all";
  }
  for (;;) {
    runner_.cv_.wait(lock, [&] { return a_.requests.acked || !pendingRequest().empty(); });
    const std::string req = pendingRequest();
    if (req == "abort" || req == "stop") {
      a_.status.prompt.reset();
      return Next::EndRun;  // the caller's safe point records why
    }
    if (req == "pause") {
      if (pauseHere(stage, index, lock) == Next::EndRun) return Next::EndRun;
      continue;
    }
    break;
  }
  a_.status.prompt.reset();
  const std::string by = a_.requests.ack_by, via = a_.requests.ack_via;
  lock.unlock();
  record(doc::kAck, {{"prompt_seq", d->seq},
                     {"stage", stage.name},
                     {"by", by},
                     {"via", via},
                     {"waited_s", std::chrono::duration<double>(clock_.now() - asked).count()}});
  return Next::Continue;
}

ProtocolRunner::Execution::Next ProtocolRunner::Execution::runStage(size_t index) {
  const Stage& s = protocol_.stages[index];
  {
    std::lock_guard lock(runner_.mutex_);
    a_.status.stage = s.name;
    a_.status.stage_index = int(index);
    a_.status.stage_elapsed_s = 0;
    a_.stage_clock = StageClock{};
    a_.stage_clock.started = clock_.now();
    a_.stage_clock.held_since = a_.stage_clock.started;  // not started until the prompt is acknowledged
  }
  if (s.kind == StageKind::Reference && !a_.request.references_from.empty()) {
    reference_id_ = a_.request.references_from;
    record(doc::kStage, {{"phase", "skipped"},
                         {"stage", s.name},
                         {"stage_index", index},
                         {"reason", "the run was started with the references of capture " + reference_id_}});
    return Next::Continue;
  }
  if (awaitPrompt(s, index) == Next::EndRun) return Next::EndRun;
  if (s.simulation && rig_.identity().simulated) {
    if (Status st = rig_.loadScene(*s.simulation); !st.ok()) {
      end("fail",
          fmt::format("stage '{}': loading scene '{}': {}", s.name, s.simulation->scene, messageOf(st)));
      return Next::EndRun;
    }
  }
  {
    std::lock_guard lock(runner_.mutex_);
    a_.stage_clock = StageClock{};
    a_.stage_clock.started = clock_.now();
    a_.stage_clock.length_s = s.duration_s;
  }
  for (auto& [kind, sus] : suspenders_) sus->reset();
  json start = {{"phase", "start"},         {"stage", s.name},
                {"stage_index", index},     {"kind", toString(s.kind)},
                {"resumable", s.resumable}, {"protocol_time_s", protocol_time_s_}};
  if (s.duration_s) start["duration_s"] = *s.duration_s;
  if (s.count) start["count"] = *s.count;
  start["cadence_s"] = s.cadence_s ? json(*s.cadence_s) : json("fastest");
  if (auto t = rig_.sceneTimeS()) start["scene_time_s"] = *t;
  record(doc::kStage, std::move(start));
  if (s.kind == StageKind::Subject) runScene(true);
  StageStats stats;
  const Next n = s.kind == StageKind::Reference ? referenceStage(s, index) : subjectStage(s, index, stats);
  runScene(false);
  json endDoc = stageEnd(s, index, stats, n == Next::EndRun ? (ended_ ? exit_status_ : "ended") : "complete");
  if (s.kind == StageKind::Subject) protocol_time_s_ += endDoc.value("active_s", 0.0);
  record(doc::kStage, std::move(endDoc));
  if (n != Next::EndRun) ++stages_done_;
  return n == Next::EndRun ? Next::EndRun : Next::Continue;
}

void ProtocolRunner::Execution::finishProcessing() {
  setState(RunState::Finishing);
  {
    std::unique_lock lock(runner_.mutex_);
    runner_.cv_.wait(lock, [&] {
      return a_.processing_pending.empty() || a_.requests.abort || a_.requests.stop || a_.requests.shutdown;
    });
    if (a_.requests.abort)
      end("abort", "aborted by " + a_.requests.abort_by + " while processing finished" +
                       (a_.requests.abort_reason.empty() ? "" : ": " + a_.requests.abort_reason));
  }
  cancelPendingProcessing("ended before their processing");
}

void ProtocolRunner::Execution::cancelPendingProcessing(const std::string& why) {
  std::vector<std::string> left;
  {
    std::lock_guard lock(runner_.mutex_);
    left.assign(a_.processing_pending.begin(), a_.processing_pending.end());
    a_.processing_cancelled_by_run.insert(left.begin(), left.end());
  }
  if (left.empty()) return;
  // The capture controller's cancel, as for a client's CancelProcessing: each ends "cancelled".
  rig_.cancelProcessing(left, "the run " + a_.id + " " + why);
  record(
      doc::kWarning,
      {{"kind", "processing_cancelled"},
       {"captures", left},
       {"by", "run"},
       {"message", fmt::format("processing of {} capture(s) was cancelled: the run {}", left.size(), why)}});
}

void ProtocolRunner::Execution::writeStop() {
  json body = {{"exit_status", exit_status_},
               {"reason", reason_},
               {"num_events", {{"captures", seq_num_}}},
               {"stages_done", stages_done_},
               {"stages_total", protocol_.stages.size()},
               {"captures_missed", missed_total_}};
  record(doc::kStop, std::move(body));
  std::lock_guard lock(runner_.mutex_);
  a_.status.state = exit_status_ == "success" ? RunState::Stopped
                    : exit_status_ == "abort" ? RunState::Aborted
                                              : RunState::Failed;
  a_.status.exit_status = exit_status_;
  a_.status.reason = reason_;
  a_.status.prompt.reset();
}

void ProtocolRunner::Execution::run() {
  writeDescriptors();
  if (protocol_.simulation && rig_.identity().simulated) {
    if (Status st = rig_.loadScene(*protocol_.simulation); !st.ok())
      end("fail", fmt::format("loading scene '{}': {}", protocol_.simulation->scene, messageOf(st)));
  }
  runScene(false);
  for (size_t i = 0; i < protocol_.stages.size() && !ended_; ++i)
    if (runStage(i) == Next::EndRun) break;
  if (!ended_) {
    std::lock_guard lock(runner_.mutex_);
    const RunRequests& q = a_.requests;
    if (q.shutdown)
      end("abort", q.abort_reason);
    else if (q.abort)
      end("abort", "aborted by " + q.abort_by + (q.abort_reason.empty() ? "" : ": " + q.abort_reason));
    else if (q.stop)
      end("success", "stopped by " + q.stop_by + (q.stop_reason.empty() ? "" : ": " + q.stop_reason));
    else
      end("success", "");
  }
  rig_.release(a_.id);
  if (exit_status_ == "success")
    finishProcessing();
  else
    cancelPendingProcessing(exit_status_ == "abort" ? "was aborted" : "failed");
  runScene(true);
  writeStop();
  a_.results->close();
  runner_.log_->info("run {} ({}): {}{}", a_.id, protocol_.name, exit_status_,
                     reason_.empty() ? "" : ": " + reason_);
  std::lock_guard lock(runner_.mutex_);
  a_.done = true;
  runner_.cv_.notify_all();
}

void ProtocolRunner::Execution::onProcessed(const ProcessingResult& r) {
  CaptureRecord rec;
  {
    std::lock_guard lock(runner_.mutex_);
    auto it = a_.captures.find(r.capture_id);
    if (it == a_.captures.end()) {
      a_.early_results[r.capture_id] = r;  // before capture() returned: handled once its event is written
      return;
    }
    rec = it->second;
    a_.processing_pending.erase(r.capture_id);
  }
  json body =
      r.state == "complete" ? roiSummary(r.results) : json{{"rois", json::object()}, {"surface", nullptr}};
  body["descriptor"] = "processed";
  body["event_seq"] = rec.event_seq;
  body["seq_num"] = rec.seq_num;
  body["capture_id"] = r.capture_id;
  body["stage"] = rec.stage;
  body["time_s"] = rec.time_s;
  body["stage_time_s"] = rec.stage_time_s;
  body["protocol_time_s"] = rec.protocol_time_s;
  body["processing"] = {{"state", r.state}, {"error", r.error}};
  bool cancelled_by_client = false;
  if (r.state == "cancelled") {
    std::lock_guard lock(runner_.mutex_);
    cancelled_by_client = !a_.processing_cancelled_by_run.count(r.capture_id);
  }
  std::vector<RoiValue> rois;
  for (const auto& [name, v] : body["rois"].items())
    if (v.is_object() && v.value("sto2_mean", json()).is_number())
      rois.push_back(
          {name, v["sto2_mean"].get<double>(),
           v.value("thb_mean_uM_cm", json()).is_number() ? v["thb_mean_uM_cm"].get<double>() : 0.0});
  record(doc::kEventUpdate, std::move(body));
  // A client cancelled it (CancelProcessing): the run's report says so among its warnings.
  if (cancelled_by_client)
    record(doc::kWarning,
           {{"kind", "processing_cancelled"},
            {"captures", {r.capture_id}},
            {"by", "client"},
            {"message", fmt::format("processing of capture {} was {}", r.capture_id, r.error)}});
  std::lock_guard lock(runner_.mutex_);
  if (!rois.empty()) {
    a_.status.last_rois = std::move(rois);
    a_.status.last_capture_id = r.capture_id;
  }
  a_.status.processing_pending = int(a_.processing_pending.size());
  runner_.cv_.notify_all();
}

}  // namespace mvhsi::daemon::protocol
