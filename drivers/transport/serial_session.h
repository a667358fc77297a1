// SPDX-License-Identifier: Apache-2.0
// The line a serial backend owns and the rules every one of them follows, inside DeviceBase's lifecycle
// (which serialises open and close and cancels an open from close()): one exchange at a time (io()), an
// open() that connects then runs the device's own start-up and leaves the right state when it fails, and a
// check() after every exchange that publishes the counters and turns a hang-up or silence (Unavailable) into
// Disconnected, so later calls fail at once.
#pragma once

#include <functional>
#include <mutex>
#include <stop_token>

#include "core/base/clock.h"
#include "drivers/common/device.h"
#include "drivers/transport/serial_backend.h"

namespace mvhsi::drivers::transport {

class SerialSession {
 public:
  using StateSetter = std::function<void(DeviceState)>;
  // `who` prefixes messages ("lctf (varispec)"); `set_state` reports faults to the device.
  SerialSession(Clock& clock, SerialEndpoint endpoint, SerialPortOpener opener, std::string who,
                StateSetter set_state);

  SerialLink& link() { return link_; }
  std::mutex& io() { return io_mutex_; }
  const SerialEndpoint& endpoint() const { return endpoint_; }
  const SerialStatus& status() const { return status_; }
  void setPhase(OpenPhase phase) { status_.setPhase(phase); }

  // For doOpen(): connects, then runs `start` (the device's start-up: its own phases, bounded, honouring
  // `cancel`). On failure the line is let go and the device left in stateAfterFailedOpen(); on success the
  // caller (DeviceBase) makes it Ready.
  Status open(std::stop_token cancel, const std::function<Status(std::stop_token)>& start);
  // For doClose(): `before_release` (io() held, line still attached) may still talk to the device.
  void close(const std::function<void()>& before_release = {}) noexcept;
  // After every exchange (io() held).
  Status check(Status st);

 private:
  // Unavailable during start-up (silence): the message names the config key of the port.
  Status withEndpoint(Status st) const;

  SerialEndpoint endpoint_;
  SerialPortOpener opener_;
  std::string who_;
  StateSetter set_state_;
  std::mutex io_mutex_;
  SerialLink link_;
  SerialStatus status_;
  bool opened_before_ = false;
};

}  // namespace mvhsi::drivers::transport
