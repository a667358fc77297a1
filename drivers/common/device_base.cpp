// SPDX-License-Identifier: Apache-2.0
#include "drivers/common/device_base.h"

namespace mvhsi::drivers {

DeviceCore::DeviceCore(DeviceInfo info)
    : info_(std::move(info)), who_(fmt::format("{} ({})", info_.id, info_.backend)) {
  properties_.setOwner(who_);
}

void DeviceCore::setState(DeviceState state, std::string_view reason) {
  const DeviceState before = state_.exchange(state);
  if (before == state) return;
  StateObserver observer;
  DeviceInfo info;
  {
    std::lock_guard lock(mutex_);
    observer = observer_;
    info = info_;
  }
  if (observer) observer(info, StateChange{before, state, std::string(reason)});
}

DeviceInfo DeviceCore::info() const {
  std::lock_guard lock(mutex_);
  return info_;
}

void DeviceCore::setIdentity(const std::string& model, const std::string& serial,
                             const std::string& firmware) {
  std::lock_guard lock(mutex_);
  if (!model.empty()) info_.model = model;
  if (!serial.empty()) info_.serial = serial;
  if (!firmware.empty()) info_.firmware = firmware;
}

void DeviceCore::setObserver(StateObserver observer) {
  std::lock_guard lock(mutex_);
  observer_ = std::move(observer);
}

TransportStatistics DeviceCore::transportStatistics() const {
  std::lock_guard lock(mutex_);
  return transport_;
}

void DeviceCore::countTransport(const std::string& counter, int64_t delta) {
  std::lock_guard lock(mutex_);
  transport_[counter] += delta;
}

Status DeviceCore::error(absl::StatusCode code, std::string_view message) const {
  return Status(code, fmt::format("{}: {}", who_, message));
}

Status DeviceCore::requireOpen() const {
  switch (state()) {
    case DeviceState::Ready:
    case DeviceState::Busy:
      return OkStatus();
    case DeviceState::Closed:
      return error(absl::StatusCode::kFailedPrecondition, "device is closed (open it first)");
    case DeviceState::Error:
      return error(absl::StatusCode::kFailedPrecondition, "device is in the error state (reopen it)");
    case DeviceState::Disconnected:
      return error(absl::StatusCode::kUnavailable,
                   "device is disconnected (check its cable and power, then reopen it)");
  }
  return error(absl::StatusCode::kInternal, "unknown device state");
}

}  // namespace mvhsi::drivers
