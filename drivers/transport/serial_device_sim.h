// SPDX-License-Identifier: Apache-2.0
// Base of the protocol simulators (VariSpec, Kurios, Cornerstone): a SerialPeer whose answers are queued
// with the time they are due, so a device can be slow (initialisation, a grating move) or busy (commands
// wait in its input queue), with the line faults of LinkFaults on top. The simulated device's state is a
// function of the times the host passes in: no clock or thread of its own, so one model serves the fake port
// on a VirtualClock and the pty in real time.
#pragma once

#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "drivers/transport/serial_peer.h"

namespace mvhsi::drivers::transport {

class SerialDeviceSim : public SerialPeer {
 public:
  void receive(std::string_view bytes, Clock::TimePoint now) final;
  std::string takeOutput(Clock::TimePoint now) final;
  std::optional<Clock::TimePoint> nextEventAt() const final;
  bool hungUp() const final { return faults_.hungUp(); }

  LinkFaults& faults() { return faults_; }
  // The cable is back at `now`: what the device sent while it was out is lost; answers still to come (a
  // move that is still running) arrive on the new line.
  void replug(Clock::TimePoint now);

 protected:
  // Subclasses run with mutex_ held.
  virtual void onBytes(std::string_view bytes, Clock::TimePoint now) = 0;
  // Processes whatever became due by `now` (queued commands after a busy period).
  virtual void advance(Clock::TimePoint now) = 0;
  // When advance() next has work, if ever.
  virtual std::optional<Clock::TimePoint> nextInternalEventAt() const = 0;

  // Queues answer bytes, due at `due`. Bytes due earlier leave first (an echo overtakes an answer that
  // waits for a move); bytes due at the same time leave in the order they were queued.
  void emit(std::string bytes, Clock::TimePoint due);
  // A complete command arrived: false if the line hangs up instead (LinkFaults::hangUpAfter).
  bool commandArrived() { return !faults_.onCommand(); }

  mutable std::mutex mutex_;

 private:
  std::deque<std::pair<Clock::TimePoint, std::string>> out_;
  LinkFaults faults_;
};

}  // namespace mvhsi::drivers::transport
