// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/fake_serial_port.h"

namespace mvhsi::drivers::transport {

using Code = absl::StatusCode;

FakeSerialPort::FakeSerialPort(std::string path, SerialPeer& peer, Clock& clock)
    : path_(std::move(path)), peer_(peer), clock_(clock) {}

bool FakeSerialPort::hungUp() const { return faults_.hungUp() || peer_.hungUp(); }

Status FakeSerialPort::checkLine() const {
  if (hungUp())
    return Status(Code::kUnavailable,
                  fmt::format("{}: line hung up (unplugged or powered off? check the cable)", path_));
  return OkStatus();
}

Status FakeSerialPort::write(std::string_view bytes) {
  MVHSI_RETURN_IF_ERROR(checkLine());
  peer_.receive(bytes, clock_.now());
  return OkStatus();
}

StatusOr<std::string> FakeSerialPort::readSome(std::chrono::nanoseconds timeout) {
  const Clock::TimePoint deadline = clock_.now() + timeout;
  for (;;) {
    MVHSI_RETURN_IF_ERROR(checkLine());
    const Clock::TimePoint now = clock_.now();
    std::string out = faults_.apply(peer_.takeOutput(now));
    if (!out.empty()) return out;
    const std::optional<Clock::TimePoint> next = peer_.nextEventAt();
    if (next && *next <= deadline) {
      // A peer event due now that yields no output (a muted answer) must not spin: step past it.
      clock_.sleepUntil(*next > now ? *next : now + std::chrono::microseconds(1));
      continue;
    }
    if (deadline > now) clock_.sleepUntil(deadline);
    MVHSI_RETURN_IF_ERROR(checkLine());
    return Status(Code::kDeadlineExceeded,
                  fmt::format("{}: nothing arrived within {:.0f} ms", path_,
                              std::chrono::duration<double, std::milli>(timeout).count()));
  }
}

Status FakeSerialPort::discardInput() {
  MVHSI_RETURN_IF_ERROR(checkLine());
  peer_.takeOutput(clock_.now());
  return OkStatus();
}

SerialPortOpener fakeOpener(std::string path, SerialPeer& peer, Clock& clock,
                            const std::atomic<bool>* plugged) {
  return [path = std::move(path), &peer, &clock, plugged](
             const std::string& requested, const SerialSettings&) -> StatusOr<std::unique_ptr<SerialPort>> {
    if (requested != path || (plugged && !plugged->load()))
      return Status(Code::kNotFound, fmt::format("{}: no such device (fake)", requested));
    return std::unique_ptr<SerialPort>(std::make_unique<FakeSerialPort>(requested, peer, clock));
  };
}

}  // namespace mvhsi::drivers::transport
