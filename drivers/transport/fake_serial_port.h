// SPDX-License-Identifier: Apache-2.0
// In-process SerialPort connected to a SerialPeer (a device simulator). Waiting goes through the injected
// Clock, so on a VirtualClock a protocol's timeouts and a device's slow initialisation run in zero wall
// time. Faults of its own, for protocol-agnostic tests: garbled answer bytes, swallowed answers (timeouts),
// hang-up; the peer's own faults (LinkFaults) apply as well.
#pragma once

#include <atomic>

#include "drivers/transport/serial_peer.h"
#include "drivers/transport/serial_port.h"

namespace mvhsi::drivers::transport {

class FakeSerialPort final : public SerialPort {
 public:
  // `peer` must outlive the port.
  FakeSerialPort(std::string path, SerialPeer& peer, Clock& clock);

  const std::string& path() const override { return path_; }
  Status write(std::string_view bytes) override;
  StatusOr<std::string> readSome(std::chrono::nanoseconds timeout) override;
  Status discardInput() override;
  bool hungUp() const override;

  void garbleNext(int bytes) { faults_.garbleNext(bytes); }
  void swallowAnswers(bool on) { faults_.mute(on); }
  void hangUp() { faults_.hangUpNow(); }

 private:
  Status checkLine() const;

  std::string path_;
  SerialPeer& peer_;
  Clock& clock_;
  LinkFaults faults_;
};

// An opener for backends under test: every open of `path` connects to `peer`; any other path is NotFound,
// and while `*plugged` is false every open is NotFound too (a device that has been unplugged).
SerialPortOpener fakeOpener(std::string path, SerialPeer& peer, Clock& clock,
                            const std::atomic<bool>* plugged = nullptr);

}  // namespace mvhsi::drivers::transport
