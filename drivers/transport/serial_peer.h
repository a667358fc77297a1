// SPDX-License-Identifier: Apache-2.0
// The device end of a serial line, for simulators: it receives the bytes the host writes and produces its
// answers over time. The same peer runs behind the in-process FakeSerialPort (on a VirtualClock: a 30 s
// initialisation takes no wall time) and behind a pseudo-terminal (PtyDeviceHost: the driver goes through
// the real termios path). Peers are thread-safe: tests poke them (faults, sync pulses) while a host runs.
#pragma once

#include <mutex>
#include <optional>
#include <string>
#include <string_view>

#include "core/base/clock.h"

namespace mvhsi::drivers::transport {

class SerialPeer {
 public:
  virtual ~SerialPeer() = default;
  // Bytes written by the host at `now`.
  virtual void receive(std::string_view bytes, Clock::TimePoint now) = 0;
  // Answer bytes due by `now`, removed from the peer.
  virtual std::string takeOutput(Clock::TimePoint now) = 0;
  // When more output (or a state change that may produce some) is due, if anything is pending.
  virtual std::optional<Clock::TimePoint> nextEventAt() const = 0;
  // The simulated device has pulled its cable: the host hangs the line up.
  virtual bool hungUp() const = 0;
};

// Line faults every device simulator offers, applied to its answers.
class LinkFaults {
 public:
  // The next `bytes` answer bytes arrive corrupted (high bit flipped: never valid ASCII).
  void garbleNext(int bytes);
  // The device keeps receiving but answers nothing (the host sees timeouts) until unmuted.
  void mute(bool on);
  // Hang up after `commands` more complete commands have been answered (0: before answering the next one).
  void hangUpAfter(int commands);
  void hangUpNow();
  // The cable is back: the line works again (the device keeps its state, as a USB adapter replugged).
  void replug();

  bool muted() const;
  bool hungUp() const;
  // Called once per complete command; true if the line hangs up instead of answering it.
  bool onCommand();
  // Applies garbling and muting to an answer.
  std::string apply(std::string answer);

 private:
  mutable std::mutex mutex_;
  int garble_ = 0;
  bool mute_ = false;
  int hang_up_after_ = -1;
  bool hung_up_ = false;
};

}  // namespace mvhsi::drivers::transport
