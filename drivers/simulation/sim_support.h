// SPDX-License-Identifier: Apache-2.0
// Timing helpers shared by the simulated backends. Every wait goes through the injected Clock, so tests run
// the real timing model on a VirtualClock in zero wall time, and zero_latency rigs skip the waits entirely.
#pragma once

#include <chrono>
#include <stop_token>
#include <string_view>

#include "core/base/clock.h"
#include "drivers/common/device_core.h"

namespace mvhsi::drivers::simulation {

inline Clock::Duration fromSeconds(double s) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double>(s > 0 ? s : 0));
}
inline Clock::Duration fromMs(double ms) { return fromSeconds(ms / 1000.0); }
inline double toSeconds(Clock::Duration d) { return std::chrono::duration<double>(d).count(); }

// Sleeps until `deadline` (no wait if it has passed); Aborted "<who>: <what> cancelled" on `cancel`.
inline Status waitUntilOrAbort(Clock& clock, Clock::TimePoint deadline, std::stop_token cancel,
                               const DeviceCore& core, std::string_view what) {
  if (cancel.stop_requested()) return core.errorf(absl::StatusCode::kAborted, "{} cancelled", what);
  if (deadline <= clock.now()) return OkStatus();
  if (!clock.sleepUntil(deadline, cancel)) return core.errorf(absl::StatusCode::kAborted, "{} cancelled", what);
  return OkStatus();
}

inline Status waitForOrAbort(Clock& clock, Clock::Duration d, std::stop_token cancel, const DeviceCore& core,
                             std::string_view what) {
  return waitUntilOrAbort(clock, clock.now() + d, std::move(cancel), core, what);
}

}  // namespace mvhsi::drivers::simulation
