// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/serial_link.h"

namespace mvhsi::drivers::transport {

using Code = absl::StatusCode;

std::string printable(std::string_view bytes) {
  std::string out;
  for (unsigned char c : bytes) {
    switch (c) {
      case '\r':
        out += "\\r";
        break;
      case '\n':
        out += "\\n";
        break;
      default:
        if (c >= 0x20 && c < 0x7f)
          out += char(c);
        else
          out += fmt::format("\\x{:02x}", c);
    }
  }
  return out;
}

void SerialLink::attach(std::unique_ptr<SerialPort> port) {
  port_ = std::move(port);
  path_ = port_ ? port_->path() : std::string();
  buffer_.clear();
}

void SerialLink::detach() noexcept {
  port_.reset();
  buffer_.clear();
}

Status SerialLink::notAttached() const {
  return Status(Code::kUnavailable,
                fmt::format("{}: the port is closed (the line hung up or the device was closed)",
                            path_.empty() ? "serial port" : path_));
}

Status SerialLink::write(std::string_view bytes) {
  if (!port_) return notAttached();
  Status st = port_->write(bytes);
  if (st.code() == Code::kUnavailable) detach();
  if (st.ok()) stats_.bytes_written += bytes.size();
  return st;
}

StatusOr<bool> SerialLink::fill(Clock::TimePoint deadline) {
  if (!port_) return notAttached();
  const Clock::TimePoint now = clock_.now();
  auto got = port_->readSome(deadline > now ? deadline - now : Clock::Duration::zero());
  if (got.ok()) {
    stats_.bytes_read += got->size();
    buffer_ += *got;
    return true;
  }
  if (got.status().code() == Code::kDeadlineExceeded) return false;
  if (got.status().code() == Code::kUnavailable) detach();
  return got.status();
}

Status SerialLink::timedOut(std::string_view waiting_for, std::chrono::nanoseconds timeout) {
  ++stats_.timeouts;
  return Status(Code::kDeadlineExceeded,
                fmt::format("{}: no {} within {:.0f} ms{}", path_, waiting_for,
                            std::chrono::duration<double, std::milli>(timeout).count(),
                            buffer_.empty() ? " (nothing received)"
                                            : fmt::format(" (received '{}')", printable(buffer_))));
}

StatusOr<std::string> SerialLink::readLine(std::string_view terminators, std::chrono::nanoseconds timeout) {
  const Clock::TimePoint deadline = clock_.now() + timeout;
  for (;;) {
    // Leading terminators (the LF of a CR LF, stray ends) are consumed: they are no part of any answer.
    size_t start = 0;
    while (start < buffer_.size() && terminators.find(buffer_[start]) != std::string_view::npos) ++start;
    buffer_.erase(0, start);
    const size_t end = buffer_.find_first_of(terminators);
    if (end != std::string::npos) {
      std::string line = buffer_.substr(0, end);
      buffer_.erase(0, end + 1);
      return line;
    }
    if (buffer_.size() > kMaxAnswerBytes) {
      ++stats_.garbled;
      const std::string head = printable(buffer_.substr(0, 64));
      buffer_.clear();
      return Status(Code::kDataLoss, fmt::format("{}: {} bytes without a line end ('{}…'): wrong baud rate?",
                                                 path_, kMaxAnswerBytes, head));
    }
    MVHSI_ASSIGN_OR_RETURN(bool more, fill(deadline));
    if (!more) return timedOut("answer line", timeout);
  }
}

StatusOr<std::string> SerialLink::readBytes(size_t count, std::chrono::nanoseconds timeout) {
  const Clock::TimePoint deadline = clock_.now() + timeout;
  while (buffer_.size() < count) {
    MVHSI_ASSIGN_OR_RETURN(bool more, fill(deadline));
    if (!more) return timedOut(fmt::format("{}-byte answer", count), timeout);
  }
  std::string out = buffer_.substr(0, count);
  buffer_.erase(0, count);
  return out;
}

StatusOr<std::string> SerialLink::readUntil(std::string_view marker, std::chrono::nanoseconds timeout) {
  const Clock::TimePoint deadline = clock_.now() + timeout;
  for (;;) {
    const size_t at = buffer_.find(marker);
    if (at != std::string::npos) {
      std::string out = buffer_.substr(0, at);
      buffer_.erase(0, at + marker.size());
      return out;
    }
    if (buffer_.size() > kMaxAnswerBytes) {
      ++stats_.garbled;
      buffer_.clear();
      return Status(Code::kDataLoss, fmt::format("{}: {} bytes without '{}': wrong baud rate?", path_,
                                                 kMaxAnswerBytes, printable(marker)));
    }
    MVHSI_ASSIGN_OR_RETURN(bool more, fill(deadline));
    if (!more) return timedOut(fmt::format("'{}'", printable(marker)), timeout);
  }
}

Status SerialLink::clearInput(std::chrono::nanoseconds quiet) {
  if (!port_) return notAttached();
  const Clock::TimePoint deadline = clock_.now() + quiet;
  // Bounded even against a device that never stops talking.
  for (;;) {
    auto more = fill(deadline);
    if (!more.ok()) return more.status();
    if (!*more || clock_.now() >= deadline) break;
  }
  buffer_.clear();
  Status st = port_->discardInput();
  if (st.code() == Code::kUnavailable) detach();
  return st;
}

}  // namespace mvhsi::drivers::transport
