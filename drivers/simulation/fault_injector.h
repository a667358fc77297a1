// SPDX-License-Identifier: Apache-2.0
// Error injection for the simulated backends: a device counts its operations (frames for a camera, tuning
// commands for a filter, band changes for a light source, pulses for a trigger) and raises the armed fault
// on the operation after `after` successful ones. Armed from the rig config or at run time through the
// device's properties (sim_fault, sim_fault_after, sim_fault_repeat), so a test can break a device mid-sweep.
#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <string_view>

#include "core/base/status.h"
#include "drivers/common/property.h"

namespace mvhsi::drivers::simulation {

enum class Fault {
  None,
  Timeout,     // the operation never completes: DeadlineExceeded after the caller's timeout
  Disconnect,  // the device vanishes: Unavailable now and on every call until it is reopened
  BadFrame,    // a frame arrives corrupt: DataLoss (cameras only)
};

std::string_view toString(Fault fault);
// "none" | "timeout" | "disconnect" | "bad_frame"; InvalidArgument otherwise.
StatusOr<Fault> parseFault(std::string_view text);

// The fault a simulated device is armed with when it is built (rig config keys sim_fault, sim_fault_after,
// sim_fault_repeat); the same-named properties change it at run time.
struct FaultInjection {
  Fault fault = Fault::None;
  int64_t after = 0;    // successful operations before it fires
  bool repeat = false;  // fire on every later operation, not once
};

class FaultInjector {
 public:
  // `bad_frame_supported`: whether this device produces frames (cameras).
  explicit FaultInjector(bool bad_frame_supported);

  // Arms `fault` to fire on the operation after `after` successful ones; once, or on every later operation
  // when `repeat`. Fault::None disarms.
  void arm(Fault fault, int64_t after = 0, bool repeat = false);
  void arm(const FaultInjection& injection) { arm(injection.fault, injection.after, injection.repeat); }
  // Call once per operation: the fault to raise for it (Fault::None almost always).
  Fault next();
  Fault armed() const;

  // Adds sim_fault / sim_fault_after / sim_fault_repeat (settable while busy) at the end of the list.
  void registerProperties(PropertySet& properties);

 private:
  mutable std::mutex mutex_;
  bool bad_frame_supported_;
  Fault fault_ = Fault::None;
  int64_t after_ = 0;      // configured delay (property value)
  int64_t remaining_ = 0;  // operations left before the fault fires
  bool repeat_ = false;
};

}  // namespace mvhsi::drivers::simulation
