// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stop_token>
#include <vector>

namespace mvhsi {

// Time source for everything that waits: exposures, filter settling, protocol stages. Injected, never global,
// so tests run device timing on a VirtualClock in zero wall time and assert the exact schedule.
class Clock {
 public:
  using Duration = std::chrono::nanoseconds;
  using TimePoint = std::chrono::steady_clock::time_point;
  using WallTime = std::chrono::system_clock::time_point;

  virtual ~Clock() = default;

  // Monotonic time: use for intervals and deadlines.
  virtual TimePoint now() const = 0;
  // Calendar time: use for timestamps written to manifests and logs.
  virtual WallTime wallNow() const = 0;
  // Blocks until `deadline`. Returns false (early) if `cancel` is requested first.
  virtual bool sleepUntil(TimePoint deadline, std::stop_token cancel = {}) = 0;

  bool sleepFor(Duration d, std::stop_token cancel = {}) { return sleepUntil(now() + d, std::move(cancel)); }
};

// The real clock. sleepUntil wakes promptly on a stop request (used for abort and SIGTERM).
class SteadyClock final : public Clock {
 public:
  TimePoint now() const override { return std::chrono::steady_clock::now(); }
  WallTime wallNow() const override { return std::chrono::system_clock::now(); }
  bool sleepUntil(TimePoint deadline, std::stop_token cancel = {}) override;
};

// The real clock run `scale` times faster (mvhsid --time-scale, simulated rigs only): every interval on it
// passes in 1/scale of the real time, so a 7-minute protocol and the devices and scene it drives take
// seconds. Its calendar time starts at the real time of construction and then advances at the same rate.
class ScaledClock final : public Clock {
 public:
  explicit ScaledClock(double scale);  // scale > 0; 1 behaves as SteadyClock

  TimePoint now() const override;
  WallTime wallNow() const override;
  bool sleepUntil(TimePoint deadline, std::stop_token cancel = {}) override;
  double scale() const { return scale_; }

 private:
  Duration scaledSince(std::chrono::steady_clock::time_point real) const;

  double scale_;
  std::chrono::steady_clock::time_point origin_;
  WallTime wall_origin_;
};

// Simulated time for tests: sleepUntil returns at once, having advanced time to the deadline, and records
// every sleep so a test can check the schedule (e.g. "settle 50 ms, then expose 200 ms").
class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(WallTime wall_start = WallTime{std::chrono::hours(24 * 365 * 50)});

  TimePoint now() const override;
  WallTime wallNow() const override;
  bool sleepUntil(TimePoint deadline, std::stop_token cancel = {}) override;

  void advance(Duration d);
  // The calendar clock is set (by an operator, or stepped by NTP) `d` later (earlier when negative);
  // monotonic time and every deadline on it are unaffected, as on a real system.
  void jumpWall(Duration d);
  std::vector<Duration> sleeps() const;  // every sleep requested so far, in order
  Duration elapsed() const;              // total virtual time since construction

 private:
  mutable std::mutex mutex_;
  TimePoint start_{};
  TimePoint now_{};
  WallTime wall_start_;
  std::vector<Duration> sleeps_;
};

}  // namespace mvhsi
