// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/serial_device_sim.h"

#include <algorithm>

namespace mvhsi::drivers::transport {

void SerialDeviceSim::receive(std::string_view bytes, Clock::TimePoint now) {
  std::lock_guard lock(mutex_);
  if (faults_.hungUp()) return;
  advance(now);
  onBytes(bytes, now);
}

std::string SerialDeviceSim::takeOutput(Clock::TimePoint now) {
  std::lock_guard lock(mutex_);
  advance(now);
  std::string out;
  while (!out_.empty() && out_.front().first <= now) {
    out += out_.front().second;
    out_.pop_front();
  }
  return faults_.apply(std::move(out));
}

std::optional<Clock::TimePoint> SerialDeviceSim::nextEventAt() const {
  std::lock_guard lock(mutex_);
  std::optional<Clock::TimePoint> next = nextInternalEventAt();
  if (!out_.empty()) next = next ? std::min(*next, out_.front().first) : out_.front().first;
  return next;
}

void SerialDeviceSim::emit(std::string bytes, Clock::TimePoint due) {
  auto at = std::upper_bound(out_.begin(), out_.end(), due,
                             [](Clock::TimePoint t, const auto& entry) { return t < entry.first; });
  out_.emplace(at, due, std::move(bytes));
}

void SerialDeviceSim::replug(Clock::TimePoint now) {
  std::lock_guard lock(mutex_);
  while (!out_.empty() && out_.front().first <= now) out_.pop_front();
  faults_.replug();
}

}  // namespace mvhsi::drivers::transport
