// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/termios_serial_port.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace mvhsi::drivers::transport {
namespace {

using Code = absl::StatusCode;

std::string errnoText(int err) { return std::strerror(err); }

speed_t speedFor(int baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    default:
      return B0;
  }
}

int pollTimeoutMs(std::chrono::nanoseconds timeout) {
  if (timeout <= std::chrono::nanoseconds::zero()) return 0;
  // Round up: a 0.5 ms timeout must still wait, not spin.
  const auto ms = std::chrono::ceil<std::chrono::milliseconds>(timeout).count();
  return ms > 3'600'000 ? 3'600'000 : int(ms);
}

class TermiosSerialPort final : public SerialPort {
 public:
  TermiosSerialPort(std::string path, UniqueFd fd) : path_(std::move(path)), fd_(std::move(fd)) {}
  ~TermiosSerialPort() override {
    // Pending output would make close() wait for the line to drain (up to 30 s on a stuck adapter).
    if (fd_.valid()) ::tcflush(fd_.get(), TCIOFLUSH);
  }

  const std::string& path() const override { return path_; }
  bool hungUp() const override { return hung_up_; }

  Status write(std::string_view bytes) override {
    MVHSI_RETURN_IF_ERROR(checkLine());
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_.get(), bytes.data() + done, bytes.size() - done);
      if (n > 0) {
        done += size_t(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        MVHSI_RETURN_IF_ERROR(waitFor(POLLOUT, std::chrono::seconds(2), "writing"));
        continue;
      }
      return lineGone(n < 0 ? errno : EIO, "writing");
    }
    return OkStatus();
  }

  StatusOr<std::string> readSome(std::chrono::nanoseconds timeout) override {
    MVHSI_RETURN_IF_ERROR(checkLine());
    MVHSI_RETURN_IF_ERROR(waitFor(POLLIN, timeout, "reading"));
    char buffer[512];
    for (;;) {
      const ssize_t n = ::read(fd_.get(), buffer, sizeof buffer);
      if (n > 0) return std::string(buffer, size_t(n));
      if (n < 0 && errno == EINTR) continue;
      // poll() said readable: with VMIN=1 a read of 0 bytes is end of file, i.e. the line hung up.
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
        return Status(Code::kDeadlineExceeded, fmt::format("{}: no data", path_));
      return lineGone(n < 0 ? errno : 0, "reading");
    }
  }

  Status discardInput() override {
    MVHSI_RETURN_IF_ERROR(checkLine());
    if (::tcflush(fd_.get(), TCIFLUSH) != 0) return lineGone(errno, "flushing");
    return OkStatus();
  }

 private:
  Status checkLine() const {
    if (hung_up_)
      return Status(Code::kUnavailable,
                    fmt::format("{}: the line hung up earlier (reopen the device once it is back)", path_));
    return OkStatus();
  }

  Status lineGone(int err, std::string_view doing) {
    hung_up_ = true;
    return Status(Code::kUnavailable,
                  fmt::format("{}: line hung up while {}{} (unplugged or powered off? check the cable)",
                              path_, doing, err ? fmt::format(" ({})", errnoText(err)) : ""));
  }

  // OK when `events` is ready; DeadlineExceeded after `timeout`; Unavailable on hang-up or error.
  Status waitFor(short events, std::chrono::nanoseconds timeout, std::string_view doing) {
    pollfd p{.fd = fd_.get(), .events = events, .revents = 0};
    for (;;) {
      const int r = ::poll(&p, 1, pollTimeoutMs(timeout));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) return lineGone(errno, doing);
      if (r == 0)
        return Status(Code::kDeadlineExceeded,
                      fmt::format("{}: nothing {} within {:.0f} ms", path_,
                                  events == POLLIN ? "arrived" : "could be sent",
                                  std::chrono::duration<double, std::milli>(timeout).count()));
      // Data that arrived before a hang-up is still delivered; the hang-up shows on the next call.
      if (p.revents & events) return OkStatus();
      return lineGone(p.revents & POLLNVAL ? EBADF : EIO, doing);
    }
  }

  std::string path_;
  UniqueFd fd_;
  bool hung_up_ = false;
};

Status configureRaw8N1(int fd, const std::string& path, speed_t speed) {
  termios t{};
  if (::tcgetattr(fd, &t) != 0)
    return Status(Code::kInvalidArgument,
                  fmt::format("{}: not a serial device ({}): `port` must name a tty such as /dev/ttyUSB0",
                              path, errnoText(errno)));
  ::cfmakeraw(&t);
  t.c_cflag &= ~tcflag_t(CSIZE | PARENB | CSTOPB | CRTSCTS);
  t.c_cflag |= CS8 | CLOCAL | CREAD;
  t.c_iflag &= ~tcflag_t(IXON | IXOFF | IXANY);
  // VMIN=1 with O_NONBLOCK: no data is EAGAIN, a 0-byte read is a hang-up. Waiting is done by poll().
  t.c_cc[VMIN] = 1;
  t.c_cc[VTIME] = 0;
  if (::cfsetispeed(&t, speed) != 0 || ::cfsetospeed(&t, speed) != 0 || ::tcsetattr(fd, TCSANOW, &t) != 0)
    return Status(Code::kInvalidArgument,
                  fmt::format("{}: cannot set 8N1 raw mode ({})", path, errnoText(errno)));
  ::tcflush(fd, TCIOFLUSH);
  return OkStatus();
}

}  // namespace

void UniqueFd::reset(int fd) noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
}

bool supportedBaud(int baud) { return speedFor(baud) != B0; }

StatusOr<std::unique_ptr<SerialPort>> openTermiosPort(const std::string& path,
                                                      const SerialSettings& settings) {
  const speed_t speed = speedFor(settings.baud);
  if (speed == B0)
    return Status(Code::kInvalidArgument,
                  fmt::format("{}: baud rate {} is not supported (9600, 19200, 38400, 57600, 115200)", path,
                              settings.baud));
  UniqueFd fd(::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!fd.valid()) {
    const int err = errno;
    switch (err) {
      case ENOENT:
      case ENODEV:
      case ENXIO:
        return Status(Code::kNotFound,
                      fmt::format("{}: no such device ({}): is it plugged in? `ls /dev/serial/by-id/` lists "
                                  "the serial adapters; set `port` to one of them",
                                  path, errnoText(err)));
      case EACCES:
      case EPERM:
        return Status(Code::kPermissionDenied,
                      fmt::format("{}: permission denied: the daemon's user needs the device's group "
                                  "(usually dialout; see systemd/ and docs/drivers.md)",
                                  path));
      case EBUSY:
        return Status(
            Code::kUnavailable,
            fmt::format("{}: in use by another program (close it, e.g. a terminal emulator)", path));
      default:
        return Status(Code::kUnavailable, fmt::format("{}: cannot open ({})", path, errnoText(err)));
    }
  }
  if (!::isatty(fd.get()))
    return Status(Code::kInvalidArgument,
                  fmt::format("{}: not a serial device: `port` must name a tty such as /dev/ttyUSB0", path));
  // Exclusive use: a second opener (another daemon, a terminal) would steal answers.
  if (::ioctl(fd.get(), TIOCEXCL) != 0)
    return Status(Code::kUnavailable,
                  fmt::format("{}: cannot get exclusive access ({})", path, errnoText(errno)));
  MVHSI_RETURN_IF_ERROR(configureRaw8N1(fd.get(), path, speed));
  return std::unique_ptr<SerialPort>(std::make_unique<TermiosSerialPort>(path, std::move(fd)));
}

}  // namespace mvhsi::drivers::transport
