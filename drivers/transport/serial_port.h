// SPDX-License-Identifier: Apache-2.0
// The serial seam: a byte stream to one device (a termios port, or an in-process fake), so the protocol code
// of every serial backend runs on the same path in tests as on the bench. Errors: Unavailable when the line
// is gone (hang-up, EIO: unplugged or powered off; every later call is Unavailable too), DeadlineExceeded
// when nothing arrives in time. Messages start with the port's path; the backend prefixes its device id.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "core/base/status.h"

namespace mvhsi::drivers::transport {

// 8 data bits, no parity, 1 stop bit, no flow control, raw: what every backend here speaks.
struct SerialSettings {
  int baud = 9600;  // 9600, 19200, 38400, 57600 or 115200
};

// Counters a backend publishes so `mvhsictl devices` shows how the line behaves.
struct TransportStats {
  uint64_t bytes_written = 0;
  uint64_t bytes_read = 0;
  uint64_t timeouts = 0;    // reads that ended without the expected answer
  uint64_t garbled = 0;     // answers that did not match what the protocol expects (bad echo, junk)
  uint64_t recoveries = 0;  // buffer clears + retries after a garbled answer
  uint64_t reconnects = 0;  // successful opens after the first
};

class SerialPort {
 public:
  virtual ~SerialPort() = default;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  virtual const std::string& path() const = 0;
  // Writes every byte or fails: Unavailable on hang-up, DeadlineExceeded if the line does not drain.
  virtual Status write(std::string_view bytes) = 0;
  // Waits up to `timeout` for input and returns what has arrived (at least one byte); DeadlineExceeded when
  // nothing came, Unavailable on hang-up.
  virtual StatusOr<std::string> readSome(std::chrono::nanoseconds timeout) = 0;
  // Drops input that arrived but was not read (stale or garbled answers).
  virtual Status discardInput() = 0;
  // True once the line has hung up; the port must then be reopened.
  virtual bool hungUp() const = 0;

 protected:
  SerialPort() = default;
};

// Opens a port by path: the termios one in production, fakes in tests.
using SerialPortOpener =
    std::function<StatusOr<std::unique_ptr<SerialPort>>(const std::string& path, const SerialSettings&)>;

// True for the baud rates SerialSettings accepts.
bool supportedBaud(int baud);

}  // namespace mvhsi::drivers::transport
