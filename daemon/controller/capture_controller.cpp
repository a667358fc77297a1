// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/capture_controller.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <filesystem>

#include "daemon/controller/capture_query.h"
#include "daemon/controller/request_checks.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;
using Type = DaemonEvent::Type;

namespace {

absl::StatusCode codeForState(CaptureState state, const std::string& error) {
  if (state == CaptureState::Complete) return absl::StatusCode::kOk;
  if (state == CaptureState::Aborted) return absl::StatusCode::kAborted;
  // A failed capture: the error text carries the device/disk cause; map the common ones.
  if (error.find("No space") != std::string::npos || error.find("free disk") != std::string::npos ||
      error.find("File too large") != std::string::npos)
    return absl::StatusCode::kResourceExhausted;
  if (error.find("vanished") != std::string::npos || error.find("disconnect") != std::string::npos ||
      error.find("not answer") != std::string::npos)
    return absl::StatusCode::kUnavailable;
  if (error.find("timed out") != std::string::npos || error.find("did not arrive") != std::string::npos)
    return absl::StatusCode::kDeadlineExceeded;
  if (error.find("corrupt") != std::string::npos) return absl::StatusCode::kDataLoss;
  return absl::StatusCode::kInternal;
}

// CAPTURE_FINISHED of a capture that finished before this daemon's event history began.
DaemonEvent finishedEvent(const Manifest& m) {
  DaemonEvent e;
  e.type = DaemonEvent::Type::CaptureFinished;
  e.capture_id = m.capture_id;
  e.state = std::string(toString(m.state));
  e.error = m.error;
  e.step = m.steps_done;
  e.total_steps = m.steps_total;
  e.fraction = m.steps_total > 0 ? double(m.steps_done) / m.steps_total : 0;
  e.message = fmt::format("capture {}", toString(m.state));
  e.code = codeForState(m.state, m.error);
  return e;
}

}  // namespace

CaptureController::CaptureController(DeviceManager& devices, CaptureStore& store, Catalogue& catalogue,
                                     const DaemonConfig& config, Clock& clock,
                                     std::shared_ptr<spdlog::logger> logger, PreviewHub* preview,
                                     std::shared_ptr<DevicePrompter> device_prompter)
    : devices_(devices),
      store_(store),
      catalogue_(catalogue),
      config_(config),
      clock_(clock),
      log_(logger),
      preview_(preview),
      device_prompter_(std::move(device_prompter)),
      prompts_(device_prompter_ ? device_prompter_->prompts() : std::make_shared<OperatorPrompts>()),
      sequencer_(rigDevicesWithOperator(devices), store, &catalogue, config.sequencer,
                 uint64_t(config.storage.reserve_mb * 1024 * 1024), clock, logger),
      runner_(config.processing, logger) {
  if (preview_) {
    sequencer_.setFrameObserver([this](const std::string& id, const CaptureStep& step, const cv::Mat& image) {
      preview_->publishCaptureFrame(id, step.kind == StepKind::Dslr, step.wavelength_nm, image);
    });
  }
  auto rows = catalogue_.list();
  if (rows.ok()) {
    status_.captures = int(rows->size());
    // Captures that were waiting for processing when the daemon stopped are not restarted automatically:
    // reconciliation marked them interrupted; ProcessCapture reruns them.
  }
  processing_thread_ = std::jthread([this](std::stop_token st) { processingThread(st); });
  devices_.setEventListener([this](const DeviceEvent& e) { onDeviceEvent(e); });
  if (device_prompter_)
    device_prompter_->route([this] { return runningCapture(); },
                            [this](const OperatorPrompt& p) { publishDevicePrompt(p); });
}

// The rig's devices, and the operator to ask for what the rig cannot do itself (the prompts of the running
// capture are acknowledged through acknowledgePrompt()).
RigDevices CaptureController::rigDevicesWithOperator(const DeviceManager& devices) {
  RigDevices d = devices.rigDevices();
  d.ask_operator = [this](const std::string& owner, const OperatorAction& action, const std::string& text,
                          const std::function<void(uint64_t)>& announce, std::stop_token cancel) {
    return prompts_->ask(
        owner, action, text, [&](const OperatorPrompt& p) { announce(p.id); }, cancel);
  };
  return d;
}

StatusOr<OperatorPrompt> CaptureController::acknowledgePrompt(const std::string& capture_id,
                                                              uint64_t prompt_id) {
  MVHSI_RETURN_IF_ERROR(checkOptionalCaptureId("capture_id", capture_id));
  MVHSI_ASSIGN_OR_RETURN(OperatorPrompt p, prompts_->acknowledge(capture_id, prompt_id));
  log_->info("capture {}: the operator acknowledged: {}", p.owner, p.text);
  return p;
}

CaptureController::~CaptureController() {
  if (device_prompter_) device_prompter_->route({}, {});
  devices_.setEventListener({});
  shutdown("daemon stopping");
}

std::string CaptureController::runningCapture() const {
  std::lock_guard lock(mutex_);
  return capture_running_ ? status_.capture_id : std::string();
}

// A device asks the operator (a manual lamp to be switched): in the running capture's events, where the
// operator watches, or on the daemon's channel.
void CaptureController::publishDevicePrompt(const OperatorPrompt& p) {
  log_->info("{}: waiting for the operator: {}", toString(p.action), p.text);
  DaemonEvent e;
  e.type = Type::OperatorPrompt;
  e.capture_id = p.owner.empty() ? std::string(EventHub::kDaemonChannel) : p.owner;
  e.prompt_id = p.id;
  e.prompt_action = p.action;
  e.message = fmt::format("{} (mvhsictl ack{})", p.text, p.owner.empty() ? "" : " " + p.owner);
  e.time = formatUtc(clock_.wallNow());
  events_.publish(e);
}

// A device lost, back or failing to open: logged, on the daemon's channel and in the running capture's
// events (`mvhsictl capture` shows why a step waits or fails).
void CaptureController::onDeviceEvent(const DeviceEvent& ev) {
  const std::string role(drivers::toString(ev.role));
  if (ev.connection == Connection::Connected)
    log_->info("{}: {} ({})", role, toString(ev.connection), ev.message);
  else
    log_->warn("{}: {} ({})", role, toString(ev.connection), ev.message);
  DaemonEvent e;
  e.type = Type::DeviceChanged;
  e.device = ev.role;
  e.device_state = ev.state;
  e.connection = ev.connection;
  e.message = fmt::format("{} {}: {}", role, toString(ev.connection), ev.message);
  e.time = formatUtc(clock_.wallNow());
  const std::string running = runningCapture();
  e.capture_id = EventHub::kDaemonChannel;
  events_.publish(e);
  if (running.empty()) return;
  e.capture_id = running;
  events_.publish(e);
}

bool CaptureController::running() const {
  std::lock_guard lock(mutex_);
  return capture_running_;
}

StatusOr<std::string> CaptureController::start(const CaptureRequest& request, bool skip_processing,
                                               EventHub::Callback subscriber, uint64_t* token) {
  MVHSI_RETURN_IF_ERROR(checkCaptureRequest(request));
  std::thread previous;
  {
    std::unique_lock lock(mutex_);
    if (stopping_) return absl::UnavailableError("the daemon is shutting down; retry when it is back");
    MVHSI_RETURN_IF_ERROR(checkRigHolder(request.run_id, "start captures"));
    if (capture_running_ || starting_)
      return absl::FailedPreconditionError(
          fmt::format("capture {} is running; wait for it to finish or abort it (mvhsictl abort)",
                      status_.capture_id.empty() ? "(starting)" : status_.capture_id));
    // The capture holds the rig from here: new property changes and scene loads are refused, those under
    // way finish first (a property write, a scene load: short).
    starting_ = true;
    cv_.wait(lock, [&] { return reconfiguring_ == 0; });
    previous = std::move(capture_thread_);
  }
  // The previous capture's thread may still be queueing its processing: join it without holding the lock.
  if (previous.joinable()) previous.join();
  // Planning and waiting for the cameras happen outside the lock, so status requests never wait for them.
  devices_.acquisition().acquire();  // a preview frame in flight finishes first (≤ one exposure)
  devices_.setCaptureActive(true);
  auto plan = sequencer_.plan(request);
  std::lock_guard lock(mutex_);
  starting_ = false;
  if (!plan.ok() || stopping_) {
    devices_.setCaptureActive(false);
    devices_.acquisition().release();
    if (!plan.ok()) return plan.status();
    return absl::UnavailableError("the daemon is shutting down; retry when it is back");
  }
  control_ = std::make_unique<CaptureControl>();
  capture_running_ = true;
  status_.state = "capturing";
  status_.capture_id = plan->id;
  status_.step = 0;
  status_.total_steps = int(plan->steps.size());
  status_.step_message = "starting";
  if (subscriber) *token = events_.subscribe(plan->id, std::move(subscriber));
  const std::string id = plan->id;
  capture_thread_ = std::thread([this, p = std::move(*plan), skip_processing]() mutable {
    captureThread(std::move(p), skip_processing);
  });
  return id;
}

void CaptureController::onProgress(const ProgressEvent& ev) {
  DaemonEvent e;
  switch (ev.type) {
    case ProgressEvent::Type::Started:
      e.type = Type::Started;
      break;
    case ProgressEvent::Type::StepStarted:
      e.type = Type::StepStarted;
      break;
    case ProgressEvent::Type::StepFinished:
      e.type = Type::StepFinished;
      break;
    case ProgressEvent::Type::Retrying:
      e.type = Type::Retrying;
      break;
    case ProgressEvent::Type::OperatorPrompt:
      e.type = Type::OperatorPrompt;
      e.prompt_id = ev.prompt_id;
      e.prompt_action = ev.prompt_action;
      break;
    case ProgressEvent::Type::Finished:
      return;  // published by captureThread with the processing decision
  }
  e.capture_id = ev.capture_id;
  e.step = ev.step;
  e.total_steps = ev.total_steps;
  e.step_kind = std::string(toString(ev.step_kind));
  e.wavelength_nm = ev.wavelength_nm;
  e.exposure_s = ev.exposure_s;
  e.message = ev.message;
  e.file = ev.file;
  e.time = formatUtc(ev.time);
  e.fraction = ev.total_steps > 0
                   ? double(ev.step + (ev.type == ProgressEvent::Type::StepFinished ? 1 : 0)) / ev.total_steps
                   : 0;
  {
    std::lock_guard lock(mutex_);
    status_.step = ev.step;
    status_.step_message = ev.message;
  }
  events_.publish(e);
}

bool CaptureController::wantsProcessing(const Manifest& m) const {
  return config_.processing.enabled && m.state == CaptureState::Complete && m.kind == CaptureKind::Subject;
}

void CaptureController::publishFinal(const CaptureResult& r, bool processing_follows) {
  DaemonEvent e;
  e.type = Type::CaptureFinished;
  e.capture_id = r.id;
  e.state = std::string(toString(r.state));
  e.error = r.error;
  e.step = r.manifest.steps_done;
  e.total_steps = r.manifest.steps_total;
  e.fraction = r.manifest.steps_total > 0 ? double(r.manifest.steps_done) / r.manifest.steps_total : 0;
  e.time = formatUtc(clock_.wallNow());
  e.message = r.state == CaptureState::Complete ? "capture complete"
                                                : fmt::format("capture {}: {}", toString(r.state), r.error);
  e.code = codeForState(r.state, r.error);
  e.processing_follows = processing_follows;
  events_.publish(e);
}

void CaptureController::captureThread(CapturePlan plan, bool skip_processing) {
  // Encoding, checksumming and (simulated) rendering are CPU work that can wait a little; the API threads
  // must not: nice this thread so status and preview stay responsive during a capture. Device timing is
  // sleep-driven and barely affected.
  ::setpriority(PRIO_PROCESS, pid_t(::syscall(SYS_gettid)), 5);
  CaptureControl* control;
  {
    std::lock_guard lock(mutex_);
    control = control_.get();
  }
  CaptureResult r = sequencer_.run(plan, *control, [this](const ProgressEvent& ev) { onProgress(ev); });
  devices_.setCaptureActive(false);
  devices_.acquisition().release();
  bool process = !skip_processing && wantsProcessing(r.manifest);
  {
    std::lock_guard lock(mutex_);
    if (stopping_) process = false;
    status_.last_capture_id = r.id;
    status_.last_capture_state = std::string(toString(r.state));
    status_.last_error = r.error;
    status_.captures += 1;
    status_.capture_id.clear();
    status_.step = status_.total_steps = 0;
    status_.step_message.clear();
    if (!stopping_) status_.state = "idle";
  }
  if (r.state == CaptureState::Complete && r.manifest.kind == CaptureKind::Subject) {
    const ProcessingState pstate = process ? ProcessingState::Queued : ProcessingState::Skipped;
    Status st = catalogue_.setProcessing(r.id, pstate, skip_processing ? "not requested" : "", "");
    if (!st.ok()) log_->warn("capture {}: {}", r.id, messageOf(st));
  }
  // Idle before the final event goes out: a client that starts the next capture as soon as it sees
  // CAPTURE_FINISHED must not be told that this one is still running. Queued under the same lock: a client
  // that cancels the processing as soon as it sees the event finds it queued.
  std::lock_guard lock(mutex_);
  capture_running_ = false;
  publishFinal(r, process);
  if (process) {
    processing_queue_.push_back(r.id);
    status_.processing_queued = int(processing_queue_.size());
  }
  cv_.notify_all();
}

Status CaptureController::process(const std::string& id, EventHub::Callback subscriber, uint64_t* token) {
  auto m = readCaptureManifest(store_, id);
  if (!m.ok()) return m.status();
  if (m->state != CaptureState::Complete || m->kind != CaptureKind::Subject)
    return absl::FailedPreconditionError(
        fmt::format("capture {} is a {} capture in state {}: only complete subject captures are processed",
                    id, toString(m->kind), toString(m->state)));
  std::lock_guard lock(mutex_);
  if (stopping_) return absl::UnavailableError("the daemon is shutting down");
  if (processing_now_ == id ||
      std::find(processing_queue_.begin(), processing_queue_.end(), id) != processing_queue_.end())
    return absl::FailedPreconditionError(fmt::format("capture {} is already being processed", id));
  MVHSI_RETURN_IF_ERROR(catalogue_.setProcessing(id, ProcessingState::Queued, "", ""));
  // This run's events only: the subscriber (and later watchers) must not take an earlier run's for it.
  events_.beginProcessing(id, finishedEvent(*m));
  if (subscriber) *token = events_.subscribe(id, std::move(subscriber), EventHub::Replay::None);
  processing_queue_.push_back(id);
  status_.processing_queued = int(processing_queue_.size());
  cv_.notify_all();
  return OkStatus();
}

StatusOr<std::vector<DaemonEvent>> CaptureController::watch(const std::string& id, bool include_processing,
                                                            EventHub::Callback subscriber, uint64_t* token) {
  // The running capture is watchable from the moment the status names it, before its first event and its
  // manifest exist (a client that read the id from GetStatus would otherwise get NOT_FOUND).
  bool running = false;
  {
    std::lock_guard lock(mutex_);
    running = capture_running_ && status_.capture_id == id;
  }
  if (running || events_.hasHistory(id)) {
    *token = events_.subscribe(id, std::move(subscriber));
    return std::vector<DaemonEvent>{};
  }
  MVHSI_ASSIGN_OR_RETURN(Manifest m, readCaptureManifest(store_, id));
  std::vector<DaemonEvent> events = {finishedEvent(m)};
  auto row = catalogue_.get(id);
  if (!include_processing || !row.ok() || !row->has_value()) return events;
  // Processing that ended before the history began: its outcome, as the catalogue recorded it.
  const CatalogueEntry& entry = **row;
  if (entry.processing_state != ProcessingState::Complete &&
      entry.processing_state != ProcessingState::Failed &&
      entry.processing_state != ProcessingState::Interrupted &&
      entry.processing_state != ProcessingState::Cancelled)
    return events;
  events.front().processing_follows = true;
  DaemonEvent done =
      processingFinished(id, entry.processing_state, entry.processing_error, entry.processing_code);
  done.time = entry.processing_finished_at;
  events.push_back(std::move(done));
  return events;
}

StatusOr<std::string> CaptureController::abort(const std::string& id, const std::string& reason) {
  MVHSI_RETURN_IF_ERROR(checkOptionalCaptureId("id", id));
  MVHSI_RETURN_IF_ERROR(checkText("reason", reason, kReasonLimit));
  std::lock_guard lock(mutex_);
  if (!capture_running_) return absl::FailedPreconditionError("no capture is running");
  if (!id.empty() && id != status_.capture_id)
    return absl::NotFoundError(
        fmt::format("capture {} is not running (running: {})", id, status_.capture_id));
  control_->abort(reason.empty() ? "aborted by the operator" : "aborted by the operator: " + reason);
  log_->info("capture {}: abort requested{}", status_.capture_id, reason.empty() ? "" : ": " + reason);
  return status_.capture_id;
}

Status CaptureController::stopAfterStep(const std::string& id, const std::string& reason) {
  std::lock_guard lock(mutex_);
  if (!capture_running_ || status_.capture_id != id)
    return absl::FailedPreconditionError(fmt::format("capture {} is not running", id));
  control_->stopAfterStep(reason);
  return OkStatus();
}

std::filesystem::path CaptureController::regionsFor(const Manifest& m) const {
  if (m.run.id.empty()) return {};
  const fs::path p = store_.root() / "runs" / m.run.id / "regions.json";
  std::error_code ec;
  return fs::is_regular_file(p, ec) ? p : fs::path();
}

void CaptureController::shutdown(const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    if (!stopping_) {
      stopping_ = true;
      status_.state = "stopping";
    }
    if (capture_running_ && control_) control_->stopAfterStep(reason);
  }
  processing_thread_.request_stop();
  cv_.notify_all();
  if (capture_thread_.joinable()) capture_thread_.join();
  if (processing_thread_.joinable()) processing_thread_.join();
}

void CaptureController::abortNow(const std::string& reason) {
  std::lock_guard lock(mutex_);
  if (capture_running_ && control_) control_->abort(reason);
}

StatusSnapshot CaptureController::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

}  // namespace mvhsi::daemon
