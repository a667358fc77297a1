// SPDX-License-Identifier: Apache-2.0
// What every ASCII serial protocol here needs on top of a SerialPort: a receive buffer, reads of a line, a
// byte count or up to a marker, each with its own deadline (on the injected Clock), and the transport
// counters. Errors: DeadlineExceeded (says what had arrived), DataLoss (an answer too long to be one),
// Unavailable (the port hung up; the link then drops the port, so later calls fail at once).
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <string_view>

#include "core/base/clock.h"
#include "drivers/transport/serial_port.h"

namespace mvhsi::drivers::transport {

class SerialLink {
 public:
  explicit SerialLink(Clock& clock) : clock_(clock) {}

  void attach(std::unique_ptr<SerialPort> port);
  // Drops the port (closing it). Counters survive, so a reopened device keeps its history.
  void detach() noexcept;
  bool attached() const { return port_ != nullptr; }
  const std::string& path() const { return path_; }

  Status write(std::string_view bytes);
  // The next non-empty line ending in any character of `terminators`, without it. Empty lines (the LF of a
  // CR LF pair, stray terminators) are skipped.
  StatusOr<std::string> readLine(std::string_view terminators, std::chrono::nanoseconds timeout);
  StatusOr<std::string> readBytes(size_t count, std::chrono::nanoseconds timeout);
  // Everything before `marker` (the marker is consumed).
  StatusOr<std::string> readUntil(std::string_view marker, std::chrono::nanoseconds timeout);
  // Waits `quiet` for stragglers, then drops every byte received so far.
  Status clearInput(std::chrono::nanoseconds quiet);

  // Bytes received but not consumed yet: after a timeout, whatever part of an answer did arrive.
  const std::string& buffered() const { return buffer_; }

  TransportStats& stats() { return stats_; }
  const TransportStats& stats() const { return stats_; }

  static constexpr size_t kMaxAnswerBytes = 4096;

 private:
  // Reads more into buffer_ until `deadline`; false when the deadline passed without data.
  StatusOr<bool> fill(Clock::TimePoint deadline);
  Status timedOut(std::string_view waiting_for, std::chrono::nanoseconds timeout);
  Status notAttached() const;

  Clock& clock_;
  std::unique_ptr<SerialPort> port_;
  std::string path_;
  std::string buffer_;
  TransportStats stats_;
};

// `bytes` with control and non-ASCII characters escaped ("W 550\r" → "W 550\\r"), for error messages.
std::string printable(std::string_view bytes);

}  // namespace mvhsi::drivers::transport
