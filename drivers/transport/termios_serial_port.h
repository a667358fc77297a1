// SPDX-License-Identifier: Apache-2.0
// SerialPort over a POSIX tty (USB-serial adapters such as the FTDI in the VariSpec controller, RS-232 ports,
// pseudo-terminals): opened exclusively, raw 8N1 with no flow control, reads through poll() with a timeout.
// A hang-up (USB unplug, the far end of a pty closing) or EIO makes the port Unavailable for good.
#pragma once

#include "drivers/transport/serial_port.h"

namespace mvhsi::drivers::transport {

// Owns a file descriptor; closes it once.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() { reset(); }
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept {
    if (this != &other) reset(other.release());
    return *this;
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;

  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }
  void reset(int fd = -1) noexcept;

 private:
  int fd_ = -1;
};

// Errors name the path and what to do: NotFound (no such device: check `port`), PermissionDenied (the user
// needs the device's group, usually dialout), Unavailable (in use by another program), InvalidArgument (not a
// tty, or an unsupported baud rate).
StatusOr<std::unique_ptr<SerialPort>> openTermiosPort(const std::string& path,
                                                      const SerialSettings& settings);

}  // namespace mvhsi::drivers::transport
