// SPDX-License-Identifier: Apache-2.0
// The controller as the rig's holder: property writes, scene loads and deletes atomic with the capture slot,
// and a protocol run's claim on the rig.
#include <filesystem>

#include "daemon/controller/capture_controller.h"
#include "daemon/controller/capture_query.h"
#include "daemon/controller/request_checks.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;

bool CaptureController::beginReconfiguring() {
  std::lock_guard lock(mutex_);
  if (capture_running_ || starting_) return false;
  ++reconfiguring_;
  return true;
}

void CaptureController::endReconfiguring() {
  std::lock_guard lock(mutex_);
  --reconfiguring_;
  cv_.notify_all();
}

StatusOr<PropertySnapshot> CaptureController::setProperty(const std::string& role, const std::string& name,
                                                          const std::optional<drivers::PropertyValue>& value,
                                                          const std::string& text) {
  {
    std::lock_guard lock(mutex_);
    const auto r = drivers::parseDeviceRole(role);
    const drivers::Device* d = r ? devices_.rig().device(*r) : nullptr;
    const std::optional<drivers::PropertyDescriptor> desc =
        d ? d->properties().find(name) : std::optional<drivers::PropertyDescriptor>();
    if (desc && !desc->settable_while_busy)
      MVHSI_RETURN_IF_ERROR(checkRigHolder("", fmt::format("change {}.{}", role, name).c_str()));
  }
  // Either no capture can start until the value is written, or one holds the rig and only properties
  // settable while busy go through: decided once, so a capture starting meanwhile cannot slip in between.
  const bool exclusive = beginReconfiguring();
  auto p = devices_.setProperty(role, name, value, text, /*capture_holds_rig=*/!exclusive);
  if (exclusive) endReconfiguring();
  if (p.ok()) log_->info("{}.{} set to {}", role, name, p->value ? drivers::toString(*p->value) : "?");
  return p;
}

Status CaptureController::loadScene(const std::string& scene,
                                    const std::map<std::string, std::string>& params) {
  auto* world = devices_.rig().world();
  if (!world)
    return absl::FailedPreconditionError("this rig is not simulated: scenes exist only on simulated rigs");
  {
    std::lock_guard lock(mutex_);
    MVHSI_RETURN_IF_ERROR(checkRigHolder("", "load scenes"));
  }
  if (!beginReconfiguring())
    return absl::FailedPreconditionError("a capture is running; load the scene between captures");
  Status st = world->loadScene(scene, params);
  endReconfiguring();
  MVHSI_RETURN_IF_ERROR(st);
  log_->info("scene '{}' loaded", scene);
  return OkStatus();
}

Status CaptureController::deleteCapture(const std::string& id, bool force) {
  {
    std::lock_guard lock(mutex_);
    if (capture_running_ && status_.capture_id == id)
      return absl::FailedPreconditionError(fmt::format("capture {} is running; abort it first", id));
    if (processing_now_ == id ||
        std::find(processing_queue_.begin(), processing_queue_.end(), id) != processing_queue_.end())
      return absl::FailedPreconditionError(fmt::format("capture {} is being processed; wait for it", id));
  }
  if (!force) {
    MVHSI_ASSIGN_OR_RETURN(auto users, catalogue_.referencing(id));
    if (!users.empty())
      return absl::FailedPreconditionError(
          fmt::format("capture {} holds the white/dark references of {} capture(s) (e.g. {}); delete those "
                      "first or use --force",
                      id, users.size(), users.front()));
  }
  MVHSI_RETURN_IF_ERROR(store_.deleteCapture(id));
  MVHSI_RETURN_IF_ERROR(catalogue_.remove(id));
  std::lock_guard lock(mutex_);
  status_.captures = std::max(0, status_.captures - 1);
  log_->info("capture {}: deleted", id);
  return OkStatus();
}

Status CaptureController::checkRigHolder(const std::string& run_id, const char* what) const {
  if (rig_holder_.empty() || run_id == rig_holder_) return OkStatus();
  return absl::FailedPreconditionError(fmt::format(
      "{} holds the rig: no one else can {} until it ends (mvhsictl protocol show {}; stop or abort it with "
      "mvhsictl protocol stop|abort)",
      rig_holder_description_, what, rig_holder_));
}

Status CaptureController::claimRig(const std::string& run_id, const std::string& description) {
  std::lock_guard lock(mutex_);
  if (stopping_) return absl::UnavailableError("the daemon is shutting down; retry when it is back");
  if (!rig_holder_.empty())
    return absl::FailedPreconditionError(fmt::format("{} holds the rig", rig_holder_description_));
  if (capture_running_ || starting_)
    return absl::FailedPreconditionError(fmt::format(
        "capture {} is running; wait for it to finish or abort it (mvhsictl abort), then start the run",
        status_.capture_id.empty() ? "(starting)" : status_.capture_id));
  rig_holder_ = run_id;
  rig_holder_description_ = description;
  status_.run_id = run_id;
  log_->info("{} holds the rig", description);
  return OkStatus();
}

void CaptureController::releaseRig(const std::string& run_id) {
  std::lock_guard lock(mutex_);
  if (rig_holder_ != run_id) return;
  log_->info("{} released the rig", rig_holder_description_);
  rig_holder_.clear();
  rig_holder_description_.clear();
  status_.run_id.clear();
}

}  // namespace mvhsi::daemon
