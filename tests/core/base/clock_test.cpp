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
