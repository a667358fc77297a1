// SPDX-License-Identifier: Apache-2.0
// Owns the rig's devices for the daemon: lists them with their properties, sets properties with the rules
// of docs/api.md (during a capture only settable_while_busy properties), gives the sequencer its devices and
// the simulated rig's hooks, and serialises the CCD/DSLR between a capture and the live preview.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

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
  explicit DeviceManager(std::unique_ptr<drivers::Rig> rig);
  ~DeviceManager();

  drivers::Rig& rig() { return *rig_; }
  // Opens every device; failures are returned (joined) but the daemon runs on without those devices.
  Status openAll();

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
  std::unique_ptr<drivers::Rig> rig_;
  AcquisitionLock acquisition_;
  std::atomic<bool> capture_active_{false};
};

}  // namespace mvhsi::daemon
