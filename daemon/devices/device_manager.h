// SPDX-License-Identifier: Apache-2.0
// Owns the rig's devices for the daemon: keeps each connected (a DeviceSupervisor per device: background
// open at start, reconnection with back-off when one is lost, each change reported as a DeviceEvent), lists
// them with their properties and connection, sets properties with the rules of docs/api.md (during a capture
// only settable_while_busy properties), gives the sequencer its devices and the simulated rig's hooks, and
// serialises the CCD/DSLR between a capture and the live preview.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "daemon/devices/device_supervisor.h"
#include "daemon/devices/rig_devices.h"
#include "drivers/rig/rig.h"

namespace mvhsi::daemon {

struct PropertySnapshot {
  drivers::PropertyDescriptor descriptor;
  std::optional<drivers::PropertyValue> value;
  std::string error;  // why value is missing
};

struct DeviceSnapshot {
  drivers::DeviceRole role = drivers::DeviceRole::Ccd;
  drivers::DeviceInfo info;
  drivers::DeviceState state = drivers::DeviceState::Closed;
  bool in_use = false;
  ConnectionStatus connection;
  double next_attempt_in_s = 0;  // connecting or lost after a failed open: until the next one
  drivers::TransportStatistics transport;
  std::vector<PropertySnapshot> properties;
};

// Exclusive use of the cameras, taken by a capture for its whole run (acquired and released on different
// threads, hence not a std::mutex) and by the preview for each frame it grabs.
class AcquisitionLock {
 public:
  void acquire() {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return !held_; });
    held_ = true;
  }
  bool tryAcquire() {
    std::lock_guard lock(mutex_);
    if (held_) return false;
    held_ = true;
    return true;
  }
  void release() {
    {
      std::lock_guard lock(mutex_);
      held_ = false;
    }
    cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool held_ = false;
};

class DeviceManager {
 public:
  DeviceManager(std::unique_ptr<drivers::Rig> rig, Clock& clock, ReconnectPolicy policy = {});
  ~DeviceManager();  // stops the supervisors, then closes every device

  drivers::Rig& rig() { return *rig_; }
  // Opens every device in the background and keeps it connected; returns at once.
  void start();
  // Opens every device now; failures are returned (joined) but the daemon runs on without those devices.
  Status openAll();
  // Where device changes go (the daemon's event stream). Set before start().
  void setEventListener(std::function<void(const DeviceEvent&)> listener);

  std::vector<DeviceSnapshot> list(bool with_properties) const;
  // NotFound for an unknown role (naming the configured ones).
  StatusOr<DeviceSnapshot> get(const std::string& role) const;
  // Typed value or text (parsed by the property's type). With `capture_holds_rig` (the caller decided so,
  // under the capture controller's lock) FailedPrecondition unless the property is settable_while_busy.
  StatusOr<PropertySnapshot> setProperty(const std::string& role, const std::string& name,
                                         const std::optional<drivers::PropertyValue>& value,
                                         const std::string& text, bool capture_holds_rig);

  RigDevices rigDevices() const;

  AcquisitionLock& acquisition() { return acquisition_; }
  void setCaptureActive(bool active) { capture_active_.store(active); }
  bool captureActive() const { return capture_active_.load(); }

 private:
  DeviceSnapshot snapshot(drivers::DeviceRole role, bool with_properties) const;
  // The configured role named `role` (from a request); NotFound naming the configured ones otherwise.
  StatusOr<drivers::DeviceRole> find(const std::string& role) const;
  void onEvent(const DeviceEvent& event);

  std::unique_ptr<drivers::Rig> rig_;
  Clock& clock_;
  AcquisitionLock acquisition_;
  std::atomic<bool> capture_active_{false};
  mutable std::mutex listener_mutex_;
  std::function<void(const DeviceEvent&)> listener_;                              // listener_mutex_
  std::map<drivers::DeviceRole, std::unique_ptr<DeviceSupervisor>> supervisors_;  // after rig_: go first
};

}  // namespace mvhsi::daemon
