// SPDX-License-Identifier: Apache-2.0
// The base of every simulated backend: DeviceBase plus what all of them share — the rig's SimWorld and
// Clock, the zero-latency switch, and fault injection (armed from SimDeviceConfig::faults, changed at run
// time through the sim_fault* properties). Every wait goes through the injected Clock, so tests run the real
// timing model on a VirtualClock in zero wall time, and zero-latency rigs skip the waits entirely.
#pragma once

#include <chrono>
#include <stop_token>
#include <string>
#include <string_view>

#include "core/base/clock.h"
#include "drivers/common/device_base.h"
#include "drivers/simulation/fault_injector.h"
#include "drivers/simulation/scene_renderer.h"

namespace mvhsi::drivers::simulation {

// What every simulated device's config has. Each backend's config derives from it and names its defaults.
struct SimDeviceConfig {
  SimDeviceConfig(std::string default_id, std::string default_model, std::string default_serial)
      : id(std::move(default_id)), model(std::move(default_model)), serial(std::move(default_serial)) {}
  std::string id;  // the role: "ccd", "lctf", …
  std::string model;
  std::string serial;
  bool zero_latency = false;  // no waiting at all (exposures, settling, transfers take no time)
  FaultInjection faults;      // armed at construction
};

inline Clock::Duration fromSeconds(double s) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double>(s > 0 ? s : 0));
}
inline Clock::Duration fromMs(double ms) { return fromSeconds(ms / 1000.0); }
inline double toSeconds(Clock::Duration d) { return std::chrono::duration<double>(d).count(); }

template <class Interface>
class SimDevice : public DeviceBase<Interface> {
 public:
  FaultInjector& faults() { return faults_; }

 protected:
  // `frames`: the device produces frames, so bad_frame is one of its faults (cameras).
  SimDevice(const SimDeviceConfig& config, DeviceKind kind, SimWorld& world, Clock& clock, bool frames)
      : DeviceBase<Interface>(DeviceInfo{.id = config.id,
                                         .kind = kind,
                                         .backend = "sim",
                                         .model = config.model,
                                         .serial = config.serial,
                                         .firmware = "sim-1"}),
        world_(world),
        clock_(clock),
        zero_latency_(config.zero_latency),
        faults_(frames) {
    faults_.arm(config.faults);
    faults_.registerProperties(this->properties());
  }

  bool zeroLatency() const { return zero_latency_; }
  // How long something that takes `d` takes on this device: nothing on a zero-latency rig.
  Clock::Duration latency(Clock::Duration d) const { return zero_latency_ ? Clock::Duration::zero() : d; }
  Clock::Duration latencyMs(double ms) const { return latency(fromMs(ms)); }
  // Spends `ms` of device time (a command round trip, a transfer); nothing on a zero-latency rig.
  void spendMs(double ms) {
    if (!zero_latency_) clock_.sleepFor(fromMs(ms));
  }

  // The fault for this operation (Fault::None almost always); counts operations and faults as the device's
  // transport statistics.
  Fault nextFault() {
    const Fault f = faults_.next();
    this->countTransport("operations");
    if (f != Fault::None) this->countTransport(std::string("injected_") + std::string(toString(f)));
    return f;
  }

  // The device vanished: Disconnected (every call Unavailable until open()), and this Unavailable error.
  Status disconnect(std::string_view message) {
    this->setState(DeviceState::Disconnected, message);
    return this->error(absl::StatusCode::kUnavailable, message);
  }

  // Sleeps until `deadline` (no wait if it has passed); Aborted "<who>: <what> cancelled" on `cancel`.
  Status waitUntil(Clock::TimePoint deadline, std::stop_token cancel, std::string_view what) {
    if (cancel.stop_requested()) return this->errorf(absl::StatusCode::kAborted, "{} cancelled", what);
    if (deadline <= clock_.now()) return OkStatus();
    if (!clock_.sleepUntil(deadline, cancel))
      return this->errorf(absl::StatusCode::kAborted, "{} cancelled", what);
    return OkStatus();
  }
  Status waitFor(Clock::Duration d, std::stop_token cancel, std::string_view what) {
    return waitUntil(clock_.now() + d, std::move(cancel), what);
  }
  // Waits until `settled` (a settling filter, a switching light): when that lies beyond `timeout`, waits the
  // timeout out and returns DeadlineExceeded "<who>: <not_ready> after N ms"; Aborted on `cancel`.
  Status waitSettledWithin(Clock::TimePoint settled, Clock::Duration timeout, std::stop_token cancel,
                           std::string_view what, std::string_view not_ready) {
    const Clock::TimePoint deadline = clock_.now() + timeout;
    if (settled > deadline) {
      MVHSI_RETURN_IF_ERROR(waitUntil(deadline, cancel, what));
      return this->errorf(absl::StatusCode::kDeadlineExceeded, "{} after {:.0f} ms", not_ready,
                          toSeconds(timeout) * 1000);
    }
    return waitUntil(settled, std::move(cancel), what);
  }

  SimWorld& world_;
  Clock& clock_;

 private:
  const bool zero_latency_;
  FaultInjector faults_;
};

}  // namespace mvhsi::drivers::simulation
