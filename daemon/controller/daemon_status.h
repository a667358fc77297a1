// SPDX-License-Identifier: Apache-2.0
// The daemon's status as GetStatus and WatchStatus report it: version, rig, what the controller is doing,
// data root and free space, the listening address and every device's state.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "daemon/controller/capture_controller.h"
#include "daemon/devices/device_manager.h"
#include "daemon/storage/capture_store.h"

namespace mvhsi::daemon {

struct DeviceStateEntry {
  drivers::DeviceRole role = drivers::DeviceRole::Ccd;
  drivers::DeviceState state = drivers::DeviceState::Closed;
};

struct DaemonStatusReport {
  std::string version, git;
  double uptime_s = 0;
  std::string rig_name;
  bool simulated = false;
  std::string renderer;
  StatusSnapshot controller;
  std::string data_root;
  uint64_t free_bytes = 0;
  std::string listen;  // host:bound port, once serving
  std::string config_file;
  std::vector<DeviceStateEntry> devices;
};

class StatusReporter {
 public:
  StatusReporter(DeviceManager& devices, const CaptureStore& store, const CaptureController& controller,
                 Clock& clock, std::string config_file);

  void setListen(std::string listen);
  DaemonStatusReport report();

 private:
  uint64_t freeBytes();

  DeviceManager& devices_;
  const CaptureStore& store_;
  const CaptureController& controller_;
  Clock& clock_;
  const std::string config_file_;
  const Clock::TimePoint started_;
  std::mutex mutex_;
  std::string listen_;
  Clock::TimePoint free_at_{};
  bool free_known_ = false;
  uint64_t free_bytes_ = 0;
};

}  // namespace mvhsi::daemon
