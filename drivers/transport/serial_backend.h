// SPDX-License-Identifier: Apache-2.0
// What the serial backends (VariSpec, Kurios, Cornerstone) share around their protocols: connecting with
// errors that name the config key to fix, the phases of a long open(), the state a failure leaves, and the
// read-only properties that show the line (port, phase, counters) without doing any I/O.
#pragma once

#include <atomic>
#include <functional>
#include <mutex>
#include <string>

#include "drivers/common/device.h"
#include "drivers/common/property.h"
#include "drivers/transport/serial_link.h"
#include "drivers/transport/serial_port.h"

namespace mvhsi::drivers::transport {

// Where a long open() is: shown by the open_phase property while the daemon opens devices in the
// background (VariSpec I1 + E1 ≈ 42 s; a Kurios warming up).
enum class OpenPhase { Closed, Connecting, Initialising, Exercising, WarmingUp, Ready, Failed };
std::string_view toString(OpenPhase phase);

struct SerialEndpoint {
  std::string port;        // the path to open
  std::string port_where;  // "rig.yaml:14: devices.lctf.port": named in connection errors
  SerialSettings settings;
};

// Opens the endpoint and attaches it to `link`. Errors: "<who>: <port_where>: <why> …" keeping the code of
// the failure (NotFound, PermissionDenied, Unavailable, InvalidArgument).
Status connect(SerialLink& link, const SerialPortOpener& opener, const SerialEndpoint& endpoint,
               std::string_view who);

// The state a failed open() leaves: Disconnected when the line could not be had or does not answer, Closed
// when cancelled, Error for anything else (a device that answers wrongly).
DeviceState stateAfterFailedOpen(const Status& status);

// A snapshot of the counters and the phase, updated by the backend after each exchange and read by
// property getters without touching the line.
class SerialStatus {
 public:
  void publish(const TransportStats& stats);
  TransportStats stats() const;
  void setPhase(OpenPhase phase) { phase_.store(phase); }
  OpenPhase phase() const { return phase_.load(); }

 private:
  mutable std::mutex mutex_;
  TransportStats stats_;
  std::atomic<OpenPhase> phase_{OpenPhase::Closed};
};

// Read-only properties: port, baud, open_phase, serial_bytes_written/read, serial_timeouts,
// serial_garbled, serial_recoveries, serial_reconnects.
void addSerialProperties(PropertySet& properties, const SerialEndpoint& endpoint, const SerialStatus& status);

}  // namespace mvhsi::drivers::transport
