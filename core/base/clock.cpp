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

ScaledClock::ScaledClock(double scale)
    : scale_(scale > 0 ? scale : 1.0),
      origin_(std::chrono::steady_clock::now()),
      wall_origin_(std::chrono::system_clock::now()) {}

Clock::Duration ScaledClock::scaledSince(std::chrono::steady_clock::time_point real) const {
  const double real_ns = double(std::chrono::duration_cast<Duration>(real - origin_).count());
  return Duration(int64_t(real_ns * scale_));
}

Clock::TimePoint ScaledClock::now() const { return origin_ + scaledSince(std::chrono::steady_clock::now()); }

Clock::WallTime ScaledClock::wallNow() const {
  return wall_origin_ + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                            scaledSince(std::chrono::steady_clock::now()));
}

bool ScaledClock::sleepUntil(TimePoint deadline, std::stop_token cancel) {
  // The real instant at which the scaled clock reaches `deadline`.
  const double scaled_ns = double(std::chrono::duration_cast<Duration>(deadline - origin_).count());
  const auto real_deadline = origin_ + Duration(int64_t(scaled_ns / scale_));
  std::mutex mutex;
  std::condition_variable_any cv;
  std::unique_lock lock(mutex);
  cv.wait_until(lock, cancel, real_deadline, [] { return false; });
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

void VirtualClock::jumpWall(Duration d) {
  std::lock_guard lock(mutex_);
  wall_start_ += std::chrono::duration_cast<std::chrono::system_clock::duration>(d);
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
