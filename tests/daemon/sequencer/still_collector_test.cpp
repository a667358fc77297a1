// SPDX-License-Identifier: Apache-2.0
// The DSLR picture's collector: it starts downloading once the camera's transfer is due by the rig's clock
// (never before, and at once for a camera with nothing to wait for), runs beside the caller, waits on the
// clock for a picture not yet due when the sweep was shorter, and turns a throwing download into an error.
#include "daemon/sequencer/still_collector.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <future>
#include <stdexcept>

namespace mvhsi::daemon {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

StoredStill picture(int width) {
  StoredStill s;
  s.entry.width = width;
  return s;
}

TEST(StillCollectorTest, StartsOnlyOnceTheTransferIsDueAndGivesTheTasksResult) {
  VirtualClock clock;
  std::atomic<int> runs = 0;
  StillCollector collector(clock, clock.now() + 1200ms, [&] {
    ++runs;
    return StatusOr<StoredStill>(picture(4288));
  });
  clock.advance(1199ms);
  collector.poll();
  EXPECT_EQ(runs.load(), 0) << "started before the camera's transfer was due";
  clock.advance(1ms);
  collector.poll();
  collector.poll();  // once started, polling again starts nothing more
  const auto taken = clock.elapsed();
  auto r = collector.take();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->entry.width, 4288);
  EXPECT_EQ(runs.load(), 1);
  EXPECT_EQ(clock.elapsed(), taken) << "a picture already due costs no wait";
}

TEST(StillCollectorTest, AfterAShortSweepTakeWaitsOnTheClockUntilThePictureIsDue) {
  VirtualClock clock;
  const Clock::TimePoint due = clock.now() + 1200ms;
  Clock::TimePoint started_at{};
  StillCollector collector(clock, due, [&] {
    started_at = clock.now();
    return StatusOr<StoredStill>(picture(1));
  });
  clock.advance(300ms);  // the sweep ends before the transfer
  ASSERT_TRUE(collector.take().ok());
  EXPECT_EQ(clock.now(), due);
  EXPECT_EQ(started_at, due) << "the download must not start before the picture is due";
}

TEST(StillCollectorTest, WithNothingToWaitForItDownloadsAtOnceBesideTheCaller) {
  VirtualClock clock;
  std::promise<void> caller_went_on;
  auto went_on = caller_went_on.get_future();
  StillCollector collector(clock, std::nullopt, [&]() -> StatusOr<StoredStill> {
    // Finishes only if the caller goes on meanwhile: the download runs on a thread of its own.
    if (went_on.wait_for(10s) != std::future_status::ready) return absl::DeadlineExceededError("ran inline");
    return picture(2);
  });
  caller_went_on.set_value();
  auto r = collector.take();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->entry.width, 2);
}

TEST(StillCollectorTest, AFailedOrThrowingDownloadIsAnErrorNamingIt) {
  VirtualClock clock;
  StillCollector failing(clock, std::nullopt,
                         [] { return StatusOr<StoredStill>(absl::DataLossError("picture is corrupt")); });
  EXPECT_EQ(failing.take().status().code(), absl::StatusCode::kDataLoss);
  StillCollector throwing(clock, std::nullopt, []() -> StatusOr<StoredStill> {
    throw std::runtime_error("encoder ran out of memory");
  });
  const Status st = throwing.take().status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(messageOf(st), HasSubstr("DSLR picture"));
  EXPECT_THAT(messageOf(st), HasSubstr("encoder ran out of memory"));
}

}  // namespace
}  // namespace mvhsi::daemon
