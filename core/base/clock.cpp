// SPDX-License-Identifier: Apache-2.0
#include "core/base/clock.h"

namespace mvhsi {

bool SteadyClock::sleepUntil(TimePoint deadline, std::stop_token cancel) {
  std::mutex mutex;
  std::condition_variable_any cv;
  std::unique_lock lock(mutex);
  // Returns true only if the predicate (stop requested) became true before the deadline.
  const bool stopped = cv.wait_until(lock, cancel, deadline, [] { return false; });
  (void)stopped;
  return !cancel.stop_requested();
}

VirtualClock::VirtualClock(WallTime wall_start) : wall_start_(wall_start) {}

Clock::TimePoint VirtualClock::now() const {
  std::lock_guard lock(mutex_);
  return now_;
}

Clock::WallTime VirtualClock::wallNow() const {
  std::lock_guard lock(mutex_);
  return wall_start_ + std::chrono::duration_cast<std::chrono::system_clock::duration>(now_ - start_);
}

bool VirtualClock::sleepUntil(TimePoint deadline, std::stop_token cancel) {
  std::lock_guard lock(mutex_);
  if (cancel.stop_requested()) return false;
  sleeps_.push_back(deadline > now_ ? deadline - now_ : Duration::zero());
  if (deadline > now_) now_ = deadline;
  return true;
}

void VirtualClock::advance(Duration d) {
  std::lock_guard lock(mutex_);
  now_ += d;
}

std::vector<Clock::Duration> VirtualClock::sleeps() const {
  std::lock_guard lock(mutex_);
  return sleeps_;
}

Clock::Duration VirtualClock::elapsed() const {
  std::lock_guard lock(mutex_);
  return now_ - start_;
}

}  // namespace mvhsi
