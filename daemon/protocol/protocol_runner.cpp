// SPDX-License-Identifier: Apache-2.0
// The runner's API: start, the requests clients send (each recorded as a document when it arrives), the live
// status and the document subscriptions.
#include "daemon/protocol/protocol_runner.h"

#include "core/base/atomic_file.h"
#include "daemon/protocol/processing_results.h"
#include "daemon/protocol/run_execution.h"

namespace mvhsi::daemon::protocol {

using nlohmann::json;

std::string_view toString(RunState state) {
  switch (state) {
    case RunState::Running:
      return "running";
    case RunState::Paused:
      return "paused";
    case RunState::Suspended:
      return "suspended";
    case RunState::Finishing:
      return "finishing";
    case RunState::Stopped:
      return "stopped";
    case RunState::Aborted:
      return "aborted";
    case RunState::Failed:
      return "failed";
  }
  return "?";
}

namespace {

json stageJson(const Stage& s) {
  json j = {{"name", s.name},
            {"kind", toString(s.kind)},
            {"resumable", s.resumable},
            {"prompt", s.prompt},
            {"content", toString(s.capture.content)}};
  if (s.duration_s) j["duration_s"] = *s.duration_s;
  if (s.count) j["count"] = *s.count;
  j["cadence_s"] = s.cadence_s ? json(*s.cadence_s) : json("fastest");
  json sus = json::array();
  for (SuspenderKind k : s.suspenders) sus.push_back(toString(k));
  j["suspenders"] = sus;
  if (!s.capture.wavelengths_nm.empty()) j["wavelengths_nm"] = s.capture.wavelengths_nm;
  if (!s.capture.exposures_s.empty()) j["exposures_s"] = s.capture.exposures_s;
  if (s.capture.mode) j["mode"] = toString(*s.capture.mode);
  if (s.simulation) j["simulation"] = {{"scene", s.simulation->scene}, {"params", s.simulation->params}};
  return j;
}

json startDocument(const std::string& id, const StartRequest& r, const RigIdentity& rig,
                   const RunnerOptions& options) {
  const Protocol& p = r.protocol;
  json stages = json::array();
  for (const Stage& s : p.stages) stages.push_back(stageJson(s));
  const SuspenderSettings& ss = p.suspenders;
  return {
      {"uid", id},
      {"protocol",
       {{"name", p.name}, {"title", p.title}, {"schema", p.schema}, {"sha256", p.sha256}, {"file", p.file}}},
      {"stages", stages},
      {"planned_captures", p.plannedCaptures()},
      {"planned_duration_s", p.plannedDurationS()},
      {"rois", regionsFile(p.rois)["regions"]},
      {"suspenders",
       {{"device_lost", {{"check_interval_s", ss.device_lost.check_interval_s}}},
        {"ambient_light",
         {{"trip_dn", ss.ambient_light.trip_dn},
          {"resume_dn", ss.ambient_light.resume_dn},
          {"exposure_s", ss.ambient_light.exposure_s}}},
        {"motion",
         {{"trip_px", ss.motion.trip_px},
          {"resume_px", ss.motion.resume_px},
          {"settle_count", ss.motion.settle_count}}}}},
      {"subject_id", r.subject_id},
      {"session_id", r.session_id},
      {"operator", r.operator_name},
      {"notes", r.notes},
      {"ack_all", r.ack_all},
      {"references_from", r.references_from},
      {"software",
       {{"name", "mvhsid"}, {"version", options.software_version}, {"git", options.software_git}}},
      {"rig",
       {{"name", rig.name},
        {"config_sha256", rig.config_sha256},
        {"calibration_id", rig.calibration_id},
        {"simulated", rig.all_simulated},
        {"renderer", rig.renderer}}},
      {"calibration_id", rig.calibration_id},
      {"time_scale", options.time_scale}};
}

}  // namespace

ProtocolRunner::ProtocolRunner(RunRig& rig, const RunStore& store, Clock& clock, RunnerOptions options,
                               std::shared_ptr<spdlog::logger> logger)
    : rig_(rig), store_(store), clock_(clock), options_(std::move(options)), log_(std::move(logger)) {}

ProtocolRunner::~ProtocolRunner() { shutdown("daemon stopping"); }

void ProtocolRunner::joinFinished() {
  std::unique_ptr<Active> old;
  {
    std::lock_guard lock(mutex_);
    if (active_ && active_->done) finished_ = std::move(active_);
    if (finished_ && finished_->done) old = std::move(finished_);
  }
  if (old && old->thread.joinable()) old->thread.join();
}

StatusOr<std::string> ProtocolRunner::start(StartRequest request) {
  joinFinished();
  const RigIdentity rig = rig_.identity();
  if (request.ack_all && !rig.all_simulated)
    return absl::FailedPreconditionError(
        "--ack-all acknowledges prompts for nobody: it is for simulated rigs only, and this rig has real "
        "devices; acknowledge each prompt (mvhsictl protocol ack)");
  auto a = std::make_unique<Active>();
  {
    std::lock_guard lock(mutex_);
    if (shutting_down_) return absl::UnavailableError("the daemon is shutting down; retry when it is back");
    if (active_)
      return absl::FailedPreconditionError(
          fmt::format("protocol run {} ({}) is active; stop or abort it first (mvhsictl protocol abort {})",
                      active_->id, active_->request.protocol.name, active_->id));
  }
  a->started = clock_.now();
  const std::vector<std::string> runs = store_.list();  // the new id sorts after the last
  a->id = nextRunId(clock_.wallNow(), runs.empty() ? std::string() : runs.back());
  const std::string description =
      fmt::format("protocol run {} ({}, subject {})", a->id, request.protocol.name, request.subject_id);
  MVHSI_RETURN_IF_ERROR(rig_.claim(a->id, description));
  auto log = RunLog::create(store_, a->id, request.protocol.source, clock_, a->started);
  if (!log.ok()) {
    rig_.release(a->id);
    return log.status();
  }
  a->log = std::move(*log);
  if (!request.protocol.rois.empty()) {
    // Processing of the run's captures reads it (CaptureController: mvhsi fuse --regions).
    Status st = writeFileAtomic(store_.runDir(a->id) / "regions.json",
                                regionsFile(request.protocol.rois).dump(2) + "\n");
    if (!st.ok()) {
      rig_.release(a->id);
      return st;
    }
  }
  a->request = std::move(request);
  a->results = std::make_shared<ResultSink>(nullptr);
  RunStatus& st = a->status;
  st.run_id = a->id;
  st.protocol = a->request.protocol.name;
  st.subject_id = a->request.subject_id;
  st.session_id = a->request.session_id;
  st.operator_name = a->request.operator_name;
  st.stages = int(a->request.protocol.stages.size());
  st.captures_planned = a->request.protocol.plannedCaptures();
  if (auto d = a->write(doc::kStart, startDocument(a->id, a->request, rig, options_)); !d.ok()) {
    rig_.release(a->id);
    return d.status();
  }
  Active* raw = a.get();
  auto execution = std::make_shared<Execution>(*this, *raw);
  a->results =
      std::make_shared<ResultSink>([execution](const ProcessingResult& r) { execution->onProcessed(r); });
  log_->info("run {}: protocol {} for subject {} started", a->id, a->request.protocol.name,
             a->request.subject_id);
  std::lock_guard lock(mutex_);
  active_ = std::move(a);
  raw->thread = std::thread([execution] { execution->run(); });
  return raw->id;
}

StatusOr<ProtocolRunner::Active*> ProtocolRunner::find(const std::string& run_id, const char* what) const {
  if (!active_ || active_->done) {
    if (!run_id.empty() && !isValidRunId(run_id))
      return absl::InvalidArgumentError(fmt::format("'{}' is not a run id", run_id));
    return absl::FailedPreconditionError(
        run_id.empty() ? fmt::format("no protocol run is active: nothing to {}", what)
                       : fmt::format("run {} is not active: nothing to {} (mvhsictl protocol show {})",
                                     run_id, what, run_id));
  }
  if (!run_id.empty() && run_id != active_->id)
    return absl::NotFoundError(fmt::format("run {} is not the active run ({})", run_id, active_->id));
  return active_.get();
}

void ProtocolRunner::wake(Active& a) {
  a.wake.request_stop();
  cv_.notify_all();
}

// Requests are recorded as documents when they arrive, under mutex_ (the run cannot end meanwhile); the run's
// thread acts on them at its next safe point.
Status ProtocolRunner::pause(const std::string& run_id, const std::string& reason, const std::string& who) {
  std::lock_guard lock(mutex_);
  MVHSI_ASSIGN_OR_RETURN(Active * a, find(run_id, "pause"));
  {
    if (a->status.state == RunState::Paused || a->requests.pause)
      return absl::FailedPreconditionError(fmt::format("run {} is already paused or pausing", a->id));
    if (a->status.state == RunState::Finishing)
      return absl::FailedPreconditionError(fmt::format(
          "run {} has taken its captures and waits for their processing: nothing to pause", a->id));
    a->requests.pause = true;
    a->requests.pause_reason = reason;
    a->requests.pause_by = who;
    a->status.pause_requested = true;
    wake(*a);
  }
  (void)a->write(doc::kInterruption, {{"kind", "pause_requested"}, {"by", who}, {"reason", reason}});
  return OkStatus();
}

Status ProtocolRunner::resume(const std::string& run_id, const std::string& who) {
  std::lock_guard lock(mutex_);
  MVHSI_ASSIGN_OR_RETURN(Active * a, find(run_id, "resume"));
  if (a->requests.pause && a->status.state != RunState::Paused) {
    // Not paused yet: the request is withdrawn.
    a->requests.pause = false;
    a->status.pause_requested = false;
    return OkStatus();
  }
  if (a->status.state != RunState::Paused)
    return absl::FailedPreconditionError(fmt::format(
        "run {} is {}, not paused{}", a->id, toString(a->status.state),
        a->status.state == RunState::Suspended ? " (a suspension resumes by itself when it clears)" : ""));
  a->requests.resume = true;
  a->requests.resume_by = who;
  wake(*a);
  return OkStatus();
}

Status ProtocolRunner::stop(const std::string& run_id, const std::string& reason, const std::string& who) {
  std::lock_guard lock(mutex_);
  MVHSI_ASSIGN_OR_RETURN(Active * a, find(run_id, "stop"));
  {
    if (a->requests.stop || a->requests.abort)
      return absl::FailedPreconditionError(fmt::format("run {} is already ending", a->id));
    a->requests.stop = true;
    a->requests.stop_reason = reason;
    a->requests.stop_by = who;
    wake(*a);
  }
  (void)a->write(doc::kInterruption, {{"kind", "stop_requested"}, {"by", who}, {"reason", reason}});
  return OkStatus();
}

Status ProtocolRunner::abort(const std::string& run_id, const std::string& reason, const std::string& who) {
  std::lock_guard lock(mutex_);
  MVHSI_ASSIGN_OR_RETURN(Active * a, find(run_id, "abort"));
  {
    if (a->requests.abort)
      return absl::FailedPreconditionError(fmt::format("run {} is already aborting", a->id));
    a->requests.abort = true;
    a->requests.abort_reason = reason;
    a->requests.abort_by = who;
    a->abort_capture.request_stop();  // the running capture and probes end now
    wake(*a);
  }
  (void)a->write(doc::kInterruption, {{"kind", "abort_requested"}, {"by", who}, {"reason", reason}});
  return OkStatus();
}

Status ProtocolRunner::acknowledge(const std::string& run_id, uint64_t prompt_seq, const std::string& who) {
  std::lock_guard lock(mutex_);
  MVHSI_ASSIGN_OR_RETURN(Active * a, find(run_id, "acknowledge"));
  if (!a->status.prompt)
    return absl::FailedPreconditionError(fmt::format("run {} is not waiting for a prompt", a->id));
  if (prompt_seq != 0 && prompt_seq != a->status.prompt->seq)
    return absl::FailedPreconditionError(fmt::format("prompt {} is not the one waiting (document {}: \"{}\")",
                                                     prompt_seq, a->status.prompt->seq,
                                                     a->status.prompt->text));
  a->requests.acked = true;
  a->requests.ack_by = who;
  a->requests.ack_via = "client";
  cv_.notify_all();
  return OkStatus();
}

std::optional<RunStatus> ProtocolRunner::status(const std::string& run_id) const {
  std::lock_guard lock(mutex_);
  const Active* a = active_ ? active_.get() : nullptr;
  if (!a || (!run_id.empty() && run_id != a->id)) return std::nullopt;
  RunStatus s = a->status;
  const Clock::TimePoint now = clock_.now();
  s.time_s = std::chrono::duration<double>(now - a->started).count();
  if (s.stage_index >= 0) {
    s.stage_elapsed_s = a->stage_clock.elapsedS(now);
    if (a->stage_clock.length_s)
      s.stage_remaining_s = std::max(0.0, *a->stage_clock.length_s - s.stage_elapsed_s);
  }
  return s;
}

std::string ProtocolRunner::activeRunId() const {
  std::lock_guard lock(mutex_);
  return active_ && !active_->done ? active_->id : "";
}

bool ProtocolRunner::subscribe(const std::string& run_id, uint64_t from_seq, DocumentCallback callback,
                               uint64_t* token) {
  std::lock_guard lock(mutex_);
  Active* a = active_ && active_->id == run_id ? active_.get() : nullptr;
  if (!a) return false;
  std::lock_guard docs(a->docs_mutex);
  for (const Document& d : a->docs)
    if (d.seq >= from_seq) callback(d);
  *token = 0;
  if (!a->closed) {
    *token = next_token_++;
    a->subscribers[*token] = std::move(callback);
  }
  return true;
}

void ProtocolRunner::unsubscribe(uint64_t token) {
  std::lock_guard lock(mutex_);
  for (Active* a : {active_.get(), finished_.get()}) {
    if (!a) continue;
    std::lock_guard docs(a->docs_mutex);
    a->subscribers.erase(token);
  }
}

void ProtocolRunner::shutdown(const std::string& reason) {
  std::unique_ptr<Active> a;
  {
    std::lock_guard lock(mutex_);
    shutting_down_ = true;
    if (active_) {
      active_->requests.shutdown = true;
      active_->requests.abort_reason = reason;
      active_->after_step.request_stop();  // the running capture finishes its step, then ends aborted
      wake(*active_);
    }
  }
  if (std::thread* t = [&]() -> std::thread* {
        std::lock_guard lock(mutex_);
        return active_ ? &active_->thread : nullptr;
      }();
      t && t->joinable())
    t->join();
  std::lock_guard lock(mutex_);
  a = std::move(active_);
  std::unique_ptr<Active> f = std::move(finished_);
  if (f && f->thread.joinable()) f->thread.join();
}

}  // namespace mvhsi::daemon::protocol
