// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/daemon_status.h"

#include "mvhsi/version.h"

namespace mvhsi::daemon {

StatusReporter::StatusReporter(DeviceManager& devices, const CaptureStore& store,
                               const CaptureController& controller, Clock& clock, std::string config_file)
    : devices_(devices),
      store_(store),
      controller_(controller),
      clock_(clock),
      config_file_(std::move(config_file)),
      started_(clock.now()) {}

void StatusReporter::setListen(std::string listen) {
  std::lock_guard lock(mutex_);
  listen_ = std::move(listen);
}

DaemonStatusReport StatusReporter::report() {
  DaemonStatusReport s;
  s.version = kVersion;
  s.git = gitRevision();
  s.uptime_s = std::chrono::duration<double>(clock_.now() - started_).count();
  drivers::Rig& rig = devices_.rig();
  s.rig_name = rig.name();
  s.simulated = rig.simulated();
  s.renderer = rig.rendererName();
  s.controller = controller_.status();
  s.data_root = store_.root().string();
  s.free_bytes = freeBytes();
  {
    std::lock_guard lock(mutex_);
    s.listen = listen_;
  }
  s.config_file = config_file_;
  for (drivers::DeviceRole role : rig.roles()) s.devices.push_back({role, rig.device(role)->state()});
  return s;
}

// statvfs at most once per second: status is polled by many clients.
uint64_t StatusReporter::freeBytes() {
  std::lock_guard lock(mutex_);
  const Clock::TimePoint now = clock_.now();
  if (!free_known_ || now - free_at_ > std::chrono::seconds(1)) {
    auto f = store_.freeBytes();
    free_bytes_ = f.ok() ? *f : 0;
    free_at_ = now;
    free_known_ = true;
  }
  return free_bytes_;
}

}  // namespace mvhsi::daemon
