// SPDX-License-Identifier: Apache-2.0
// Sequencer::run: the capture's record (manifest, catalogue, progress events) around its steps.
#include "daemon/sequencer/sequencer.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "daemon/sequencer/capture_run.h"
#include "daemon/sequencer/step_files.h"
#include "mvhsi/version.h"

namespace mvhsi::daemon {

using drivers::DeviceState;
using Code = absl::StatusCode;

std::string_view toString(StepKind kind) {
  switch (kind) {
    case StepKind::Dslr:
      return "dslr";
    case StepKind::Band:
      return "band";
    case StepKind::White:
      return "white";
    case StepKind::Dark:
      return "dark";
  }
  return "?";
}

void CaptureControl::abort(const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    if (reason_.empty()) reason_ = reason;
  }
  abort_.request_stop();
}

void CaptureControl::stopAfterStep(const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    if (reason_.empty()) reason_ = reason;
  }
  stop_.store(true);
}

std::string CaptureControl::reason() const {
  std::lock_guard lock(mutex_);
  return reason_;
}

namespace {

nlohmann::json propertiesJson(const drivers::Device& d) {
  nlohmann::json props = nlohmann::json::object();
  for (const auto& desc : d.properties().list()) {
    auto v = d.properties().get(desc.name);
    if (!v.ok()) continue;
    std::visit([&](const auto& x) { props[desc.name] = x; }, *v);
  }
  return props;
}

// A band of the manifest: what the plan asks for, with the white/dark frames of the referenced capture.
BandEntry plannedBand(const CapturePlan& plan, size_t i) {
  BandEntry b;
  b.index = int(i);
  b.wavelength_nm = plan.wavelengths_nm[i];
  b.fwhm_nm = plan.fwhm_nm;
  b.exposure_s = plan.exposures_s[i];
  if (!plan.reference) return b;
  for (const BandEntry& rb : plan.reference->bands) {
    if (std::abs(rb.wavelength_nm - b.wavelength_nm) >= 0.01) continue;
    // The reference's frames keep their own settings: the camera gain may have changed since.
    b.white = rb.white;
    b.white_exposure_s = rb.white_exposure_s;
    b.white_gain = rb.whiteGain();
    b.dark = rb.dark;
    b.dark_exposure_s = rb.dark_exposure_s;
    b.dark_gain = rb.darkGain();
  }
  return b;
}

}  // namespace

Sequencer::Sequencer(RigDevices devices, CaptureStore& store, Catalogue* catalogue, SequencerConfig config,
                     uint64_t reserve_bytes, Clock& clock, std::shared_ptr<spdlog::logger> logger)
    : devices_(std::move(devices)),
      store_(store),
      catalogue_(catalogue),
      config_(std::move(config)),
      reserve_bytes_(reserve_bytes),
      clock_(clock),
      log_(std::move(logger)) {}

Manifest Sequencer::startManifest(const CapturePlan& plan) const {
  Manifest m;
  m.capture_id = plan.id;
  m.kind = plan.kind;
  m.mode = plan.mode;
  m.subject_id = plan.request.subject_id;
  m.session_id = plan.request.session_id;
  m.notes = plan.request.notes;
  m.software.version = kVersion;
  m.software.git = gitRevision();
  m.rig.name = devices_.rig_name;
  m.rig.config_sha256 = devices_.config_sha256;
  if (devices_.scene) m.scene = devices_.scene();
  m.started_at = formatUtc(clock_.wallNow());
  m.references_from = plan.request.references_from;
  m.run.id = plan.request.run_id;
  m.run.stage = plan.request.run_stage;
  m.steps_total = int(plan.steps.size());
  const bool lctf = plan.mode == SpectralMode::Lctf;
  const std::vector<std::pair<std::string, drivers::Device*>> used = {
      {"dslr", plan.kind == CaptureKind::Subject && plan.request.multiview ? devices_.dslr : nullptr},
      {"ccd", devices_.ccd},
      {"lctf", lctf ? devices_.lctf : nullptr},
      {"lamp", lctf ? devices_.lamp : nullptr},
      {"ol490", lctf ? nullptr : devices_.ol490}};
  for (const auto& [role, d] : used) {
    if (!d) continue;
    const drivers::DeviceInfo& i = d->info();
    m.devices[role] = DeviceRecord{i.backend, i.model, i.serial, i.firmware, propertiesJson(*d)};
  }
  for (size_t i = 0; i < plan.wavelengths_nm.size(); ++i) m.bands.push_back(plannedBand(plan, i));
  return m;
}

void Sequencer::emit(Run& r, ProgressEvent ev) {
  std::lock_guard lock(r.emit_mutex);
  ev.capture_id = r.plan.id;
  ev.total_steps = int(r.plan.steps.size());
  ev.time = clock_.wallNow();
  r.progress(ev);
}

// The capture directory and its first manifest. createCapture fsyncs captures/ (the directory is durable);
// the first manifest need not be: lost by a power loss, reconciliation finds a directory without manifest
// and records it as incomplete.
Status Sequencer::begin(Run& r) {
  MVHSI_RETURN_IF_ERROR(store_.createCapture(r.plan.id));
  MVHSI_RETURN_IF_ERROR(store_.writeManifest(r.manifest, /*durable=*/false));
  if (catalogue_) {
    Status c = catalogue_->upsert(CatalogueEntry::fromManifest(r.manifest));
    if (!c.ok()) log_->warn("capture {}: {}", r.plan.id, messageOf(c));
  }
  log_->info("capture {}: started ({} mode, {} steps, kind {})", r.plan.id, toString(r.plan.mode),
             r.plan.steps.size(), toString(r.plan.kind));
  ProgressEvent ev;
  ev.type = ProgressEvent::Type::Started;
  ev.message = fmt::format("{} capture in {} mode: {} steps", toString(r.plan.kind), toString(r.plan.mode),
                           r.plan.steps.size());
  emit(r, ev);
  return OkStatus();
}

CaptureResult Sequencer::run(const CapturePlan& plan, CaptureControl& control,
                             const ProgressCallback& progress) {
  Run r{plan, control, progress, startManifest(plan)};
  r.target = left_at_rig_.target;
  r.lens_capped = left_at_rig_.lens_capped;
  if (Status st = begin(r); !st.ok()) {
    // Nothing to finish: no capture directory (or no manifest in it) to record the failure in.
    CaptureResult result{plan.id, CaptureState::Failed, messageOf(st), r.manifest};
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::Finished;
    ev.state = result.state;
    ev.error = result.error;
    ev.message = "capture failed: " + result.error;
    emit(r, ev);
    log_->error("capture {}: {}", plan.id, result.error);
    return result;
  }
  Status st = prepareOptics(r);
  if (!st.ok()) {
    r.stopped = control.stopRequested();
    st = annotate(st, "preparing the optics");
  } else {
    st = runSteps(r);
  }
  restore(r);
  if (r.stopped)
    return finish(r, CaptureState::Aborted, control.reason().empty() ? "aborted" : control.reason());
  if (!st.ok()) return finish(r, CaptureState::Failed, messageOf(st));
  return finish(r, CaptureState::Complete, "");
}

// Every step in turn, each on disk and in the manifest before the next; stops before a step once asked to.
// The steps in plan order; the DSLR's picture is fetched and written beside the sweep, and its step finishes
// once the sweep is over and the picture is on disk (whatever ended the sweep: a picture taken is kept).
Status Sequencer::runSteps(Run& r) {
  Status st = runStepsInOrder(r);
  // Frames taken are kept whatever ended the sweep: every one queued is written and entered.
  if (r.writer) {
    const Status written = r.writer->drain();
    if (st.ok()) st = written;
    r.writer.reset();
  }
  const Status still = collectStill(r, /*reshoot=*/st.ok() && !r.stopped);
  return st.ok() ? still : st;
}

Status Sequencer::runStepsInOrder(Run& r) {
  for (size_t i = 0; i < r.plan.steps.size(); ++i) {
    const CaptureStep& step = r.plan.steps[i];
    r.step_index = int(i);
    if (r.still) r.still->poll();  // the DSLR's download starts once its transfer is due
    if (r.control.stopRequested()) {
      r.stopped = true;
      return OkStatus();
    }
    ProgressEvent ev;
    ev.type = ProgressEvent::Type::StepStarted;
    ev.step = int(i);
    ev.step_kind = step.kind;
    ev.wavelength_nm = step.wavelength_nm;
    ev.exposure_s = step.exposure_s;
    ev.message = step.kind == StepKind::Dslr ? std::string("multiview shot")
                                             : fmt::format("{} {} nm, {:.3f} s", toString(step.kind),
                                                           nmLabel(step.wavelength_nm), step.exposure_s);
    emit(r, ev);
    Status st = runStep(r, i);
    if (!st.ok()) {
      r.stopped = r.control.token().stop_requested() || st.code() == Code::kAborted;
      return annotate(
          st, fmt::format("step {} ({}{})", i, toString(step.kind),
                          step.kind == StepKind::Dslr ? "" : " " + nmLabel(step.wavelength_nm) + " nm"));
    }
    // A CCD step finishes when its frame is written (recordWrites); the DSLR's after the sweep.
    if (r.still_step != i && step.kind == StepKind::Dslr) MVHSI_RETURN_IF_ERROR(stepFinished(r, i));
  }
  return OkStatus();
}

// Step `index` is written: counted, the manifest rewritten (after the last step the final, durable one
// follows at once), and reported.
Status Sequencer::stepFinished(Run& r, size_t index) {
  Manifest& m = r.manifest;
  const CaptureStep& step = r.plan.steps[index];
  ++m.steps_done;
  if (m.steps_done < m.steps_total) MVHSI_RETURN_IF_ERROR(store_.writeManifest(m, /*durable=*/false));
  ProgressEvent ev;
  ev.type = ProgressEvent::Type::StepFinished;
  ev.step = int(index);
  ev.step_kind = step.kind;
  ev.wavelength_nm = step.wavelength_nm;
  ev.exposure_s = step.exposure_s;
  ev.file = m.files.back();
  ev.message = fmt::format("wrote {}", step.file);
  emit(r, ev);
  return OkStatus();
}

CaptureResult Sequencer::finish(Run& r, CaptureState state, const std::string& error) {
  Manifest& m = r.manifest;
  m.state = state;
  m.error = error;
  m.finished_at = formatUtc(clock_.wallNow());
  Status st = store_.writeManifest(m);
  if (!st.ok()) {
    // The previous manifest (state in_progress, every frame it lists intact) stays on disk and start-up
    // reconciliation finishes the record, recovering the frames written since. Until then the capture is not
    // complete, whatever its steps did: a capture without its final manifest is no capture to process.
    log_->error("capture {}: {}", r.plan.id, messageOf(st));
    m.state = CaptureState::Failed;
    m.error = m.error.empty() ? messageOf(st) : m.error + "; " + messageOf(st);
  }
  if (catalogue_) {
    Status c = catalogue_->upsert(CatalogueEntry::fromManifest(m));
    if (!c.ok()) log_->warn("capture {}: {}", r.plan.id, messageOf(c));
  }
  ProgressEvent ev;
  ev.type = ProgressEvent::Type::Finished;
  ev.step = m.steps_done;
  ev.state = m.state;
  ev.error = m.error;
  ev.message = m.state == CaptureState::Complete ? "capture complete"
                                                 : fmt::format("capture {}: {}", toString(m.state), m.error);
  emit(r, ev);
  if (m.state == CaptureState::Complete)
    log_->info("capture {}: complete ({} files)", r.plan.id, m.files.size());
  else
    log_->warn("capture {}: {}: {}", r.plan.id, toString(m.state), m.error);
  return CaptureResult{r.plan.id, m.state, m.error, m};
}

// The scene back under the tube and every light as it was before the capture.
void Sequencer::restore(Run& r) noexcept {
  if (r.target != drivers::Target::Scene && devices_.white_target) {
    Status st = devices_.white_target->place(drivers::Target::Scene);
    if (!st.ok()) log_->warn("capture {}: restoring the scene: {}", r.plan.id, messageOf(st));
  }
  // What people must undo; the next capture asks for it before a frame that must see the subject.
  left_at_rig_ = {devices_.white_target ? drivers::Target::Scene : r.target, r.lens_capped};
  const bool tile = left_at_rig_.target != drivers::Target::Scene, cap = left_at_rig_.lens_capped;
  if (tile || cap)
    log_->info("capture {}: the operator may now {}{}{} (the next capture asks for it)", r.plan.id,
               cap ? "uncap the lens" : "", tile && cap ? " and " : "",
               tile ? "take the white tile away" : "");
  for (auto [light, on] : r.lights_before) {
    if (light->state() != DeviceState::Ready) continue;
    auto now = light->outputOn();
    if (now.ok() && *now == on) continue;
    Status st = light->setOutput(on);
    if (!st.ok()) log_->warn("capture {}: restoring {}: {}", r.plan.id, light->info().id, messageOf(st));
  }
}

}  // namespace mvhsi::daemon
