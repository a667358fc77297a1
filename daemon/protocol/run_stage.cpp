// SPDX-License-Identifier: Apache-2.0
// One stage of a run: its captures on the cadence grid, the safe points between them (pause, stop, abort,
// the suspenders), suspensions, and the stage's statistics.
#include <cmath>
#include <numeric>

#include "daemon/protocol/run_execution.h"

namespace mvhsi::daemon::protocol {

using nlohmann::json;

namespace {

double seconds(Clock::Duration d) { return std::chrono::duration<double>(d).count(); }

Clock::Duration fromSeconds(double s) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double>(std::max(0.0, s)));
}

}  // namespace

void ProtocolRunner::Execution::holdStageClock(bool hold, bool hold_scene) {
  {
    std::lock_guard lock(runner_.mutex_);
    StageClock& c = a_.stage_clock;
    const Clock::TimePoint now = clock_.now();
    if (hold && !c.held_since) c.held_since = now;
    if (!hold && c.held_since) {
      c.held += now - *c.held_since;
      c.held_since.reset();
    }
  }
  if (hold_scene) runScene(!hold);
}

void ProtocolRunner::Execution::sleepUntil(Clock::TimePoint deadline, bool* woken) {
  std::stop_token token;
  {
    std::lock_guard lock(runner_.mutex_);
    if (!pendingRequest().empty() || (a_.status.state != RunState::Suspended && a_.requests.pause)) {
      *woken = true;
      return;
    }
    if (a_.wake.stop_requested()) a_.wake = std::stop_source();  // a wake-up already handled
    token = a_.wake.get_token();
  }
  *woken = !clock_.sleepUntil(deadline, token);
}

// Pause: in a stage whose clock cannot be held it ends the run (aborted, saying why); otherwise the stage
// clock and the scene are held until resume (or stop/abort). `lock` is held on entry and on return.
ProtocolRunner::Execution::Next ProtocolRunner::Execution::pauseHere(const Stage& stage, size_t index,
                                                                     std::unique_lock<std::mutex>& lock) {
  RunRequests& q = a_.requests;
  const std::string by = q.pause_by, reason = q.pause_reason;
  q.pause = false;
  a_.status.pause_requested = false;
  const bool stage_running = !a_.stage_clock.held_since;
  if (stage_running && !stage.resumable) {
    end("abort",
        fmt::format("paused by {} during stage '{}', which cannot be resumed (its tissue state changes "
                    "while the rig waits){}",
                    by, stage.name, reason.empty() ? "" : ": " + reason));
    lock.unlock();
    record(doc::kInterruption, {{"kind", "pause"},
                                {"stage", stage.name},
                                {"stage_index", index},
                                {"by", by},
                                {"reason", reason},
                                {"resumable", false},
                                {"effect", "the run is aborted: this stage cannot be resumed"}});
    lock.lock();
    return Next::EndRun;
  }
  lock.unlock();
  // The stage clock and the scene are held before anyone can see the run as paused.
  const Clock::TimePoint paused_at = clock_.now();
  if (stage_running) holdStageClock(true, true);
  double stage_time_s = 0;
  {
    std::lock_guard l(runner_.mutex_);
    stage_time_s = a_.stage_clock.elapsedS(paused_at);
    a_.status.state = RunState::Paused;
  }
  record(doc::kInterruption, {{"kind", "pause"},
                              {"stage", stage.name},
                              {"stage_index", index},
                              {"by", by},
                              {"reason", reason},
                              {"resumable", true},
                              {"stage_time_s", stage_time_s}});
  lock.lock();
  runner_.cv_.wait(lock, [&] { return q.resume || q.abort || q.stop || q.shutdown; });
  if (!q.resume) return Next::Continue;  // the caller's safe point handles stop/abort
  q.resume = false;
  a_.status.state = RunState::Running;
  const std::string resumed_by = q.resume_by;
  lock.unlock();
  record(doc::kInterruption, {{"kind", "resume"},
                              {"stage", stage.name},
                              {"stage_index", index},
                              {"by", resumed_by},
                              {"paused_s", seconds(clock_.now() - paused_at)}});
  if (stage_running) holdStageClock(false, true);
  lock.lock();
  return Next::Continue;
}

// A suspension: recorded, the stage clock held if the stage allows it (else it runs on and the captures due
// meanwhile are missed), the condition re-checked every check interval until it clears.
ProtocolRunner::Execution::Next ProtocolRunner::Execution::suspend(const Stage& stage, size_t index,
                                                                   Suspender* suspender,
                                                                   const std::string& why) {
  const bool hold = stage.resumable;
  const std::string name(toString(suspender->kind()));
  record(doc::kInterruption,
         {{"kind", "suspend"},
          {"suspender", name},
          {"stage", stage.name},
          {"stage_index", index},
          {"reason", why},
          {"stage_clock", hold ? "held" : "running (captures due meanwhile are missed)"}});
  runner_.log_->warn("run {}: suspended in stage '{}': {}", a_.id, stage.name, why);
  {
    std::lock_guard lock(runner_.mutex_);
    a_.status.state = RunState::Suspended;
    a_.status.suspension = why;
  }
  if (hold) holdStageClock(true, true);
  const Clock::TimePoint since = clock_.now();
  std::string detail;
  Next outcome = Next::Continue;
  for (int checks = 1;; ++checks) {
    {
      std::lock_guard lock(runner_.mutex_);
      if (a_.requests.abort || a_.requests.shutdown || a_.requests.stop) {
        outcome = Next::EndRun;  // pause requests wait until the suspension is over
        break;
      }
      if (!hold && a_.stage_clock.length_s &&
          a_.stage_clock.elapsedS(clock_.now()) >= *a_.stage_clock.length_s) {
        outcome = Next::EndStage;
        detail = "the stage's time ran out while suspended";
        break;
      }
    }
    bool woken = false;
    sleepUntil(clock_.now() + fromSeconds(suspender->checkIntervalS()), &woken);
    if (woken) continue;
    auto clear = suspender->cleared(stage, a_.abort_capture.get_token(), &detail);
    if (!clear.ok()) {
      detail = messageOf(clear.status());
      continue;
    }
    if (*clear) {
      detail += fmt::format(" (after {} check(s))", checks);
      break;
    }
  }
  if (outcome != Next::EndRun)
    record(doc::kInterruption,
           {{"kind", outcome == Next::Continue ? "unsuspend" : "suspension_outlasted_stage"},
            {"suspender", name},
            {"stage", stage.name},
            {"stage_index", index},
            {"detail", detail},
            {"suspended_s", seconds(clock_.now() - since)}});
  if (hold) holdStageClock(false, true);
  std::lock_guard lock(runner_.mutex_);
  if (a_.status.state == RunState::Suspended) a_.status.state = RunState::Running;
  a_.status.suspension.clear();
  return outcome;
}

// Between captures: requests first (abort, stop, pause), then (with `probe`) the stage's suspenders,
// device_lost first.
ProtocolRunner::Execution::Next ProtocolRunner::Execution::safePoint(const Stage& stage, size_t index,
                                                                     bool probe) {
  for (;;) {
    {
      std::unique_lock lock(runner_.mutex_);
      const std::string req = pendingRequest();
      if (req == "abort" || req == "stop") return Next::EndRun;
      if (req == "pause") {
        if (pauseHere(stage, index, lock) == Next::EndRun) return Next::EndRun;
        continue;
      }
    }
    if (!probe) return Next::Continue;
    bool suspended = false;
    for (SuspenderKind k : {SuspenderKind::DeviceLost, SuspenderKind::AmbientLight, SuspenderKind::Motion}) {
      if (!stage.suspenders.count(k)) continue;
      Suspender* s = suspenders_.at(k).get();
      auto why = s->check(stage, a_.abort_capture.get_token());
      if (!why.ok()) {
        // The probe itself failed: a device is gone (the device_lost suspender waits for it) or it is an
        // error.
        if (why.status().code() == absl::StatusCode::kAborted) return Next::EndRun;
        if (!stage.suspenders.count(SuspenderKind::DeviceLost)) {
          end("fail", fmt::format("stage '{}': the {} probe failed: {}", stage.name, toString(k),
                                  messageOf(why.status())));
          return Next::EndRun;
        }
        why = std::optional<std::string>("device lost: " + messageOf(why.status()));
        s = suspenders_.at(SuspenderKind::DeviceLost).get();
      }
      if (!*why) continue;
      const Next n = suspend(stage, index, s, **why);
      if (n != Next::Continue) return n;
      suspended = true;
      break;
    }
    if (!suspended) return Next::Continue;
  }
}

CaptureRequest ProtocolRunner::Execution::requestFor(const Stage& stage) const {
  const Stage* source =
      stage.kind == StageKind::Reference ? nextSubjectStage(size_t(&stage - &protocol_.stages[0])) : &stage;
  const CaptureSpec& c = source ? source->capture : stage.capture;
  CaptureRequest r;
  r.kind = stage.kind == StageKind::Reference ? CaptureKind::Reference : CaptureKind::Subject;
  r.wavelengths_nm = c.wavelengths_nm;
  r.exposures_s = c.exposures_s;
  r.mode = c.mode;
  r.subject_id = a_.request.subject_id;
  r.session_id = a_.request.session_id;
  r.notes = a_.request.notes;
  r.run_id = a_.id;
  r.run_stage = stage.name;
  if (stage.kind == StageKind::Reference) {
    r.white = r.dark = true;
  } else {
    r.multiview = c.content == Content::Full;
    r.references_from = reference_id_;
  }
  return r;
}

ProtocolRunner::Execution::Next ProtocolRunner::Execution::handleFailure(const Stage& stage, size_t index,
                                                                         const CaptureOutcome& o) {
  if (o.code == absl::StatusCode::kUnavailable && stage.suspenders.count(SuspenderKind::DeviceLost))
    return suspend(stage, index, suspenders_.at(SuspenderKind::DeviceLost).get(),
                   fmt::format("device lost: capture {} failed: {}", o.capture_id, o.error));
  end("fail", fmt::format("stage '{}': capture {} failed: {}", stage.name, o.capture_id, o.error));
  return Next::EndRun;
}

ProtocolRunner::Execution::Next ProtocolRunner::Execution::capture(const Stage& stage, size_t index,
                                                                   double planned_s, double late_s,
                                                                   StageStats& stats) {
  const CaptureRequest req = requestFor(stage);
  const Clock::TimePoint t0 = clock_.now();
  const double time_s = a_.log->runTimeS();
  double stage_time_s = 0;
  {
    std::lock_guard lock(runner_.mutex_);
    stage_time_s = a_.stage_clock.elapsedS(t0);
  }
  const RunRig::Stop stop{a_.abort_capture.get_token(), a_.after_step.get_token()};
  std::shared_ptr<ResultSink> sink = a_.results;
  auto o = rig_.capture(req, stop, [sink](const ProcessingResult& r) { sink->deliver(r); });
  if (!o.ok()) {
    if (o.status().code() == absl::StatusCode::kUnavailable &&
        stage.suspenders.count(SuspenderKind::DeviceLost))
      return suspend(stage, index, suspenders_.at(SuspenderKind::DeviceLost).get(),
                     "device lost: " + messageOf(o.status()));
    end("fail", fmt::format("stage '{}': the capture was refused: {}", stage.name, messageOf(o.status())));
    return Next::EndRun;
  }
  const double duration_s = seconds(clock_.now() - t0);
  ++seq_num_;
  if (stage.kind == StageKind::Reference && o->state == "complete") reference_id_ = o->capture_id;
  json body = {
      {"descriptor", "captures"},
      {"seq_num", seq_num_},
      {"capture_id", o->capture_id},
      {"stage", stage.name},
      {"stage_index", index},
      {"kind", toString(req.kind)},
      {"content", stage.kind == StageKind::Reference ? "reference" : toString(stage.capture.content)},
      {"state", o->state},
      {"error", o->error},
      {"time_s", time_s},
      {"stage_time_s", stage_time_s},
      {"protocol_time_s", protocol_time_s_ + stage_time_s},
      {"planned_stage_time_s", planned_s},
      {"late_s", late_s},
      {"duration_s", duration_s},
      {"started_at", o->started_at},
      {"finished_at", o->finished_at},
      {"processing", o->processing_queued ? "queued" : "none"}};
  if (o->scene_time_s) body["scene_time_s"] = *o->scene_time_s;
  if (o->sweep_middle_offset_s) body["sweep_middle_offset_s"] = *o->sweep_middle_offset_s;
  auto d = write(doc::kEvent, std::move(body));
  std::optional<ProcessingResult> early;
  {
    std::lock_guard lock(runner_.mutex_);
    a_.status.captures = seq_num_;
    if (d.ok() && o->processing_queued) {
      a_.captures[o->capture_id] =
          CaptureRecord{d->seq, seq_num_, stage.name, time_s, stage_time_s, protocol_time_s_ + stage_time_s};
      a_.processing_pending.insert(o->capture_id);
      a_.status.processing_pending = int(a_.processing_pending.size());
      if (auto it = a_.early_results.find(o->capture_id); it != a_.early_results.end()) {
        early = it->second;
        a_.early_results.erase(it);
      }
    }
  }
  if (early) onProcessed(*early);
  if (o->state == "complete") {
    ++stats.taken;
    stats.starts_s.push_back(stage_time_s);
    return Next::Continue;
  }
  if (o->state == "aborted") return Next::EndRun;  // abort or shutdown: run() records which
  ++stats.failed;
  return handleFailure(stage, index, *o);
}

ProtocolRunner::Execution::Next ProtocolRunner::Execution::referenceStage(const Stage& stage, size_t index) {
  StageStats stats;
  const Next n = safePoint(stage, index, true);
  if (n != Next::Continue) return n;
  const Next c = capture(stage, index, 0, 0, stats);
  if (c != Next::Continue) return c;
  if (stats.taken == 0) {  // the capture failed and a suspension cleared: one more try
    const Next again = capture(stage, index, 0, 0, stats);
    if (again != Next::Continue) return again;
  }
  if (reference_id_.empty()) {
    end("fail", fmt::format("stage '{}': no reference capture completed", stage.name));
    return Next::EndRun;
  }
  return Next::Continue;
}

ProtocolRunner::Execution::Next ProtocolRunner::Execution::subjectStage(const Stage& stage, size_t index,
                                                                        StageStats& stats) {
  const bool fastest = !stage.cadence_s;
  const double cadence = stage.cadence_s.value_or(0);
  const double tolerance = runner_.options_.late_tolerance * cadence;
  auto elapsed = [&] {
    std::lock_guard lock(runner_.mutex_);
    return a_.stage_clock.elapsedS(clock_.now());
  };
  // The suspenders' first probes (a dark frame, a motion frame: seconds on a real rig) run before the
  // stage's clock starts, so its first slot is not late by their length.
  holdStageClock(true, true);
  const Next first = safePoint(stage, index, true);
  holdStageClock(false, true);
  if (first != Next::Continue) return first;
  int slot = 0;
  bool probed = true;  // the suspenders are probed once per capture, at the first safe point before it
  for (;;) {
    const Next n = safePoint(stage, index, !probed);
    probed = true;
    if (n != Next::Continue) return n;
    if (stage.count && stats.taken >= *stage.count) break;
    const double now_s = elapsed();
    const double planned = fastest ? now_s : slot * cadence;
    if (stage.duration_s && planned >= *stage.duration_s - 1e-9) break;
    if (!fastest && now_s < planned) {
      bool woken = false;
      Clock::TimePoint at;
      {
        std::lock_guard lock(runner_.mutex_);
        at = a_.stage_clock.at(planned);
      }
      sleepUntil(at, &woken);
      continue;  // back through the safe point: a request or a suspender may stand between
    }
    const double late = fastest ? 0.0 : now_s - planned;
    if (!fastest && late > tolerance) {
      // The rig fell behind by more than the tolerance: this slot (and any others already past) are missed;
      // the next capture waits for the next slot it can still keep, so the grid never drifts.
      const int next = std::max(slot + 1, int(std::ceil((now_s - tolerance) / cadence - 1e-9)));
      const int missed =
          stage.duration_s ? std::min(next, plannedCount(*stage.duration_s, cadence)) - slot : next - slot;
      stats.missed += missed;
      missed_total_ += missed;
      record(
          doc::kWarning,
          {{"kind", "cadence"},
           {"stage", stage.name},
           {"stage_index", index},
           {"slots_missed", missed},
           {"planned_stage_time_s", planned},
           {"stage_time_s", now_s},
           {"message", fmt::format("the rig cannot keep the {:.3g} s cadence of stage '{}': {} slot(s) from "
                                   "{:.1f} s missed ({:.2f} s late)",
                                   cadence, stage.name, missed, planned, late)}});
      slot = next;
      continue;
    }
    if (!fastest && late > 0.1 * cadence && !stats.warned) {
      stats.warned = true;
      record(doc::kWarning,
             {{"kind", "cadence"},
              {"stage", stage.name},
              {"stage_index", index},
              {"slots_missed", 0},
              {"planned_stage_time_s", planned},
              {"stage_time_s", now_s},
              {"message", fmt::format("stage '{}': a capture started {:.2f} s after its slot at "
                                      "{:.1f} s: the rig is barely keeping the {:.3g} s cadence",
                                      stage.name, late, planned, cadence)}});
    }
    if (late > 0) {
      stats.late_max_s = std::max(stats.late_max_s, late);
      stats.late_sum_s += late;
      ++stats.late;
    }
    const Next c = capture(stage, index, planned, late, stats);
    if (c == Next::EndRun) return c;
    if (c == Next::EndStage) break;
    ++slot;
    probed = false;
  }
  // A timed stage lasts its duration: after its last capture it waits for its end.
  while (stage.duration_s) {
    const Next n = safePoint(stage, index, false);
    if (n != Next::Continue) return n;
    if (elapsed() >= *stage.duration_s) break;
    bool woken = false;
    Clock::TimePoint at;
    {
      std::lock_guard lock(runner_.mutex_);
      at = a_.stage_clock.at(*stage.duration_s);
    }
    sleepUntil(at, &woken);
  }
  return Next::Continue;
}

json ProtocolRunner::Execution::stageEnd(const Stage& stage, size_t index, const StageStats& stats,
                                         const std::string& outcome) {
  double active_s = 0, held_s = 0;
  {
    std::lock_guard lock(runner_.mutex_);
    const Clock::TimePoint now = clock_.now();
    active_s = a_.stage_clock.elapsedS(now);
    held_s = seconds(a_.stage_clock.held + (a_.stage_clock.held_since ? now - *a_.stage_clock.held_since
                                                                      : Clock::Duration::zero()));
  }
  json j = {{"phase", "end"},
            {"stage", stage.name},
            {"stage_index", index},
            {"outcome", outcome},
            {"captures", stats.taken},
            {"captures_failed", stats.failed},
            {"slots_missed", stats.missed},
            {"active_s", active_s},
            {"held_s", held_s}};
  if (stage.kind == StageKind::Subject) {
    int planned = stage.count ? *stage.count : 0;
    if (stage.duration_s && stage.cadence_s) planned = plannedCount(*stage.duration_s, *stage.cadence_s);
    j["captures_planned"] = planned;
    j["late_max_s"] = stats.late_max_s;
    j["late_mean_s"] = stats.late ? stats.late_sum_s / stats.late : 0.0;
    if (stats.starts_s.size() > 1) {
      std::vector<double> gaps;
      for (size_t i = 1; i < stats.starts_s.size(); ++i)
        gaps.push_back(stats.starts_s[i] - stats.starts_s[i - 1]);
      j["interval_mean_s"] = std::accumulate(gaps.begin(), gaps.end(), 0.0) / double(gaps.size());
      j["interval_max_s"] = *std::max_element(gaps.begin(), gaps.end());
    }
    if (stage.cadence_s) j["cadence_kept"] = stats.missed == 0;
  }
  return j;
}

}  // namespace mvhsi::daemon::protocol
