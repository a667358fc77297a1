// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/serial_backend.h"

namespace mvhsi::drivers::transport {

using Code = absl::StatusCode;

std::string_view toString(OpenPhase phase) {
  switch (phase) {
    case OpenPhase::Closed:
      return "closed";
    case OpenPhase::Connecting:
      return "connecting";
    case OpenPhase::Initialising:
      return "initialising";
    case OpenPhase::Exercising:
      return "exercising";
    case OpenPhase::WarmingUp:
      return "warming up";
    case OpenPhase::Ready:
      return "ready";
    case OpenPhase::Failed:
      return "failed";
  }
  return "?";
}

Status connect(SerialLink& link, const SerialPortOpener& opener, const SerialEndpoint& endpoint,
               std::string_view who) {
  link.detach();
  auto port = opener(endpoint.port, endpoint.settings);
  if (!port.ok()) {
    const std::string where = endpoint.port_where.empty() ? std::string("port") : endpoint.port_where;
    return Status(port.status().code(), fmt::format("{}: {}: {}", who, where, messageOf(port.status())));
  }
  link.attach(std::move(*port));
  return OkStatus();
}

DeviceState stateAfterFailedOpen(const Status& status) {
  switch (status.code()) {
    case Code::kNotFound:
    case Code::kUnavailable:
    case Code::kPermissionDenied:
      return DeviceState::Disconnected;
    case Code::kAborted:
      return DeviceState::Closed;
    default:
      return DeviceState::Error;
  }
}

void SerialStatus::publish(const TransportStats& stats) {
  std::lock_guard lock(mutex_);
  stats_ = stats;
}

TransportStats SerialStatus::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void addSerialProperties(PropertySet& p, const SerialEndpoint& endpoint, const SerialStatus& status) {
  p.add(
      {.name = "port", .type = PropertyType::String, .description = "serial device path", .read_only = true},
      [path = endpoint.port] { return PropertyValue(path); });
  p.add(
      {.name = "baud", .type = PropertyType::Int, .description = "serial line speed, 8N1", .read_only = true},
      [baud = endpoint.settings.baud] { return PropertyValue(int64_t(baud)); });
  p.add({.name = "open_phase",
         .type = PropertyType::String,
         .description = "where open() is: connecting, initialising, exercising, warming up, ready, failed",
         .read_only = true},
        [&status] { return PropertyValue(std::string(toString(status.phase()))); });
  struct Counter {
    const char* name;
    const char* description;
    uint64_t TransportStats::*field;
  };
  static constexpr Counter kCounters[] = {
      {"serial_bytes_written", "bytes sent to the device", &TransportStats::bytes_written},
      {"serial_bytes_read", "bytes received from the device", &TransportStats::bytes_read},
      {"serial_timeouts", "answers that did not come in time", &TransportStats::timeouts},
      {"serial_garbled", "answers that were garbled (bad echo, noise)", &TransportStats::garbled},
      {"serial_recoveries", "buffer clears and retries after a garbled answer", &TransportStats::recoveries},
      {"serial_reconnects", "successful opens after the first", &TransportStats::reconnects},
  };
  for (const Counter& c : kCounters)
    p.add({.name = c.name, .type = PropertyType::Int, .description = c.description, .read_only = true},
          [&status, field = c.field] { return PropertyValue(int64_t(status.stats().*field)); });
}

}  // namespace mvhsi::drivers::transport
