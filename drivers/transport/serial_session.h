// SPDX-License-Identifier: Apache-2.0
// The line a serial backend owns and the rules every one of them follows: one exchange at a time (io()),
// an open() that connects then runs the device's own start-up, can be cancelled from another thread and
// leaves the right state when it fails, and a check() after every exchange that publishes the counters and
// turns a hang-up or silence (Unavailable) into Disconnected, so later calls fail at once.
#pragma once

#include <functional>
#include <mutex>
#include <stop_token>

#include "core/base/clock.h"
#include "drivers/common/device_core.h"
#include "drivers/transport/serial_backend.h"

namespace mvhsi::drivers::transport {

class SerialSession {
 public:
  SerialSession(Clock& clock, SerialEndpoint endpoint, SerialPortOpener opener, DeviceCore& core);

  SerialLink& link() { return link_; }
  std::mutex& io() { return io_mutex_; }
  const SerialEndpoint& endpoint() const { return endpoint_; }
  const SerialStatus& status() const { return status_; }
  void setPhase(OpenPhase phase) { status_.setPhase(phase); }

  // Idempotent when open. Connects, then runs `start` (the device's start-up: its own phases, bounded and
  // honouring the token); the device is Ready after, or in stateAfterFailedOpen() with the line let go.
  Status open(const std::function<Status(std::stop_token)>& start);
  // Makes a running open() return Aborted at its next wait.
  void cancelOpen();
  // Cancels an open, lets the line go, Closed. `before_release` (io() held) may still talk to the device.
  void close(const std::function<void()>& before_release = {}) noexcept;
  // After every exchange (io() held).
  Status check(Status st);

 private:
  // Unavailable during start-up (silence): the message names the config key of the port.
  Status withEndpoint(Status st) const;

  SerialEndpoint endpoint_;
  SerialPortOpener opener_;
  DeviceCore& core_;
  std::mutex io_mutex_;
  SerialLink link_;
  SerialStatus status_;
  std::mutex stop_mutex_;
  std::stop_source open_stop_;
  bool opened_before_ = false;
};

}  // namespace mvhsi::drivers::transport
