// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/serial_peer.h"

#include <algorithm>
#include <cstdint>

namespace mvhsi::drivers::transport {

void LinkFaults::garbleNext(int bytes) {
  std::lock_guard lock(mutex_);
  garble_ = std::max(0, bytes);
}

void LinkFaults::mute(bool on) {
  std::lock_guard lock(mutex_);
  mute_ = on;
}

void LinkFaults::hangUpAfter(int commands) {
  std::lock_guard lock(mutex_);
  hang_up_after_ = std::max(0, commands);
}

void LinkFaults::replug() {
  std::lock_guard lock(mutex_);
  hung_up_ = false;
  hang_up_after_ = -1;
}

void LinkFaults::hangUpNow() {
  std::lock_guard lock(mutex_);
  hung_up_ = true;
}

bool LinkFaults::muted() const {
  std::lock_guard lock(mutex_);
  return mute_;
}

bool LinkFaults::hungUp() const {
  std::lock_guard lock(mutex_);
  return hung_up_;
}

bool LinkFaults::onCommand() {
  std::lock_guard lock(mutex_);
  if (hang_up_after_ == 0) hung_up_ = true;
  if (hang_up_after_ > 0) --hang_up_after_;
  return hung_up_;
}

std::string LinkFaults::apply(std::string answer) {
  std::lock_guard lock(mutex_);
  if (mute_ || hung_up_) return {};
  for (char& c : answer) {
    if (garble_ == 0) break;
    c = char(uint8_t(c) ^ 0x80);
    --garble_;
  }
  return answer;
}

}  // namespace mvhsi::drivers::transport
