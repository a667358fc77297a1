// SPDX-License-Identifier: Apache-2.0
#include "core/base/clock.h"

#include <gtest/gtest.h>

#include <thread>

namespace mvhsi {
namespace {

using namespace std::chrono_literals;

TEST(VirtualClock, SleepsAdvanceTimeAndAreRecorded) {
  VirtualClock clock;
  const auto t0 = clock.now();
  EXPECT_TRUE(clock.sleepFor(50ms));
  EXPECT_TRUE(clock.sleepFor(200ms));
  EXPECT_EQ(clock.now() - t0, 250ms);
  ASSERT_EQ(clock.sleeps().size(), 2u);
  EXPECT_EQ(clock.sleeps()[0], 50ms);
  EXPECT_EQ(clock.wallNow() - VirtualClock().wallNow(), 250ms);
}

TEST(VirtualClock, CancelledSleepReturnsFalseWithoutAdvancing) {
  VirtualClock clock;
  std::stop_source stop;
  stop.request_stop();
  EXPECT_FALSE(clock.sleepFor(1s, stop.get_token()));
  EXPECT_EQ(clock.elapsed(), 0s);
}

// A 20 s sleep at 1000× takes 20 ms of real time and 20 s on the clock; its calendar time moves alike.
// Setting the calendar clock moves wallNow() only: monotonic time, and so every deadline, is untouched.
TEST(VirtualClock, AWallClockJumpLeavesMonotonicTimeAlone) {
  VirtualClock clock;
  const auto mono = clock.now();
  const auto wall = clock.wallNow();
  clock.jumpWall(-std::chrono::hours(1));
  EXPECT_EQ(clock.now(), mono);
  EXPECT_EQ(clock.wallNow(), wall - std::chrono::hours(1));
  EXPECT_TRUE(clock.sleepFor(250ms));
  EXPECT_EQ(clock.now() - mono, 250ms);
  EXPECT_EQ(clock.wallNow(), wall - std::chrono::hours(1) + 250ms);
}

TEST(ScaledClock, IntervalsPassScaleTimesFaster) {
  ScaledClock clock(1000);
  EXPECT_EQ(clock.scale(), 1000);
  const auto t0 = clock.now();
  const auto w0 = clock.wallNow();
  const auto real0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(clock.sleepFor(20s));
  const auto real = std::chrono::steady_clock::now() - real0;
  EXPECT_GE(clock.now() - t0, 20s);
  EXPECT_GE(clock.wallNow() - w0, 20s);
  EXPECT_LT(real, 10s);  // unscaled, it would have taken 20 s
  EXPECT_GE(real, 20ms);
}

TEST(ScaledClock, StopRequestWakesASleeper) {
  ScaledClock clock(2);
  std::stop_source stop;
  std::thread stopper([&] {
    std::this_thread::sleep_for(20ms);
    stop.request_stop();
  });
  EXPECT_FALSE(clock.sleepFor(3600s, stop.get_token()));
  stopper.join();
}

TEST(SteadyClock, StopRequestWakesASleeper) {
  SteadyClock clock;
  std::stop_source stop;
  std::thread stopper([&] {
    std::this_thread::sleep_for(20ms);
    stop.request_stop();
  });
  const auto t0 = clock.now();
  EXPECT_FALSE(clock.sleepFor(60s, stop.get_token()));
  EXPECT_LT(clock.now() - t0, 30s);  // woke on the stop, not the deadline
  stopper.join();
}

}  // namespace
}  // namespace mvhsi
