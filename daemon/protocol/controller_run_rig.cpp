// SPDX-License-Identifier: Apache-2.0
#include "daemon/protocol/controller_run_rig.h"

#include <regex>

#include "core/base/atomic_file.h"
#include "core/capture/manifest.h"

namespace mvhsi::daemon::protocol {

namespace fs = std::filesystem;

std::string calibrationId(const fs::path& calibration_file) {
  if (calibration_file.empty()) return "";
  auto text = readFile(calibration_file);
  if (!text.ok()) return "";
  // The header line `id: "cal-YYYYMMDDTHHMMSSZ-xxxxxx"` (docs/reconstruction.md, calibration files).
  static const std::regex kId(R"re(^id:\s*"?(cal-[0-9A-Za-z-]+)"?)re", std::regex::multiline);
  std::smatch m;
  return std::regex_search(*text, m, kId) ? m[1].str() : "";
}

ControllerRunRig::ControllerRunRig(CaptureController& controller, DeviceManager& devices, CaptureStore& store,
                                   const SequencerConfig& config, std::string calibration_id)
    : controller_(controller),
      devices_(devices),
      store_(store),
      probe_(devices, config),
      calibration_id_(std::move(calibration_id)) {
  results_thread_ = std::jthread([this](std::stop_token st) { resultsThread(st); });
}

ControllerRunRig::~ControllerRunRig() {
  results_thread_.request_stop();
  cv_.notify_all();
}

RigIdentity ControllerRunRig::identity() const {
  drivers::Rig& rig = devices_.rig();
  RigIdentity id;
  id.name = rig.name();
  id.config_sha256 = rig.configSha256();
  id.calibration_id = calibration_id_;
  id.simulated = rig.world() != nullptr;
  id.all_simulated = true;
  for (drivers::DeviceRole role : rig.roles())
    id.all_simulated = id.all_simulated && rig.device(role)->info().backend == "sim";
  id.renderer = id.simulated ? rig.rendererName() : "";
  return id;
}

Status ControllerRunRig::claim(const std::string& run_id, const std::string& description) {
  return controller_.claimRig(run_id, description);
}

void ControllerRunRig::release(const std::string& run_id) { controller_.releaseRig(run_id); }

StatusOr<CaptureOutcome> ControllerRunRig::capture(const CaptureRequest& request, const Stop& stop,
                                                   std::function<void(const ProcessingResult&)> processed) {
  struct Waiter {
    std::mutex mutex;
    std::condition_variable cv;
    bool finished = false;
    DaemonEvent final;
    uint64_t token = 0;
    bool token_known = false;
  };
  auto w = std::make_shared<Waiter>();
  auto on_event = [this, w, processed](const DaemonEvent& e) {
    // Under the hub's lock: only record and queue.
    if (e.type == DaemonEvent::Type::CaptureFinished) {
      std::lock_guard lock(w->mutex);
      w->finished = true;
      w->final = e;
      w->cv.notify_all();
    } else if (e.type == DaemonEvent::Type::ProcessingFinished) {
      uint64_t token = 0;
      {
        std::lock_guard lock(w->mutex);
        token = w->token;
      }
      std::lock_guard lock(mutex_);
      finished_.push_back({token, e.capture_id, e.state, e.error, processed});
      cv_.notify_all();
    }
  };
  uint64_t token = 0;
  MVHSI_ASSIGN_OR_RETURN(std::string id, controller_.start(request, false, on_event, &token));
  {
    std::lock_guard lock(w->mutex);
    w->token = token;
    w->token_known = true;
  }
  {
    std::stop_callback on_abort(stop.abort,
                                [&] { (void)controller_.abort(id, "the protocol run was aborted"); });
    std::stop_callback on_stop(stop.after_step, [&] {
      (void)controller_.stopAfterStep(id, "the protocol run stops with the daemon");
    });
    std::unique_lock lock(w->mutex);
    w->cv.wait(lock, [&] { return w->finished; });
  }
  CaptureOutcome o;
  o.capture_id = id;
  o.state = w->final.state;
  o.error = w->final.error;
  o.code = w->final.code;
  o.processing_queued = w->final.processing_follows;
  if (!o.processing_queued) controller_.events().unsubscribe(token);
  if (auto m = store_.readManifest(id); m.ok()) {
    o.started_at = m->started_at;
    o.finished_at = m->finished_at;
    if (m->scene) o.scene_time_s = m->scene->second;
    o.sweep_middle_offset_s = capture::sweepMiddleOffsetS(*m);
  }
  return o;
}

void ControllerRunRig::resultsThread(std::stop_token stop) {
  for (;;) {
    Finished f;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, stop, [&] { return !finished_.empty(); });
      if (stop.stop_requested()) return;
      f = std::move(finished_.front());
      finished_.pop_front();
    }
    controller_.events().unsubscribe(f.token);
    ProcessingResult r{f.capture_id, f.state, f.error, nlohmann::json::object()};
    if (f.state == "complete") {
      auto text = readFile(store_.captureDir(f.capture_id) / "processed" / "results.json");
      if (text.ok()) {
        r.results = nlohmann::json::parse(*text, nullptr, false);
        if (r.results.is_discarded()) {
          r.results = nlohmann::json::object();
          r.error = "processed/results.json is not JSON";
        }
      } else {
        r.error = messageOf(text.status());
      }
    }
    if (f.processed) f.processed(r);
  }
}

void ControllerRunRig::cancelProcessing(const std::vector<std::string>& capture_ids,
                                        const std::string& reason) {
  controller_.cancelProcessing(capture_ids, reason);
}

Status ControllerRunRig::loadScene(const SceneSetup& scene) {
  auto* world = devices_.rig().world();
  if (!world) return absl::FailedPreconditionError("this rig is not simulated: it has no scenes");
  return world->loadScene(scene.scene, scene.params);
}

void ControllerRunRig::holdSceneTime(bool hold) {
  if (auto* world = devices_.rig().world()) world->holdSceneTime(hold);
}

std::optional<double> ControllerRunRig::sceneTimeS() const {
  if (auto* world = devices_.rig().world()) return world->sceneTimeS();
  return std::nullopt;
}

}  // namespace mvhsi::daemon::protocol
