// SPDX-License-Identifier: Apache-2.0
#include "drivers/common/device_base.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <thread>

#include "drivers/trigger/trigger.h"

namespace mvhsi::drivers {
namespace {

using ::testing::HasSubstr;

// The smallest backend: what DeviceBase leaves to it, counted.
class CountingTrigger final : public DeviceBase<Trigger> {
 public:
  CountingTrigger()
      : DeviceBase(DeviceInfo{.id = "trigger", .kind = DeviceKind::Trigger, .backend = "test"}) {}
  ~CountingTrigger() override { close(); }
  std::vector<TriggerLine> lines() const override { return {}; }
  Status setLine(std::string_view, bool) override { return requireOpen(); }
  Status pulse(std::string_view, std::chrono::nanoseconds) override {
    MVHSI_RETURN_IF_ERROR(requireOpen());
    setState(DeviceState::Disconnected);
    return error(absl::StatusCode::kUnavailable, "chip vanished");
  }
  StatusOr<std::optional<EdgeEvent>> waitEdge(std::string_view, std::chrono::nanoseconds,
                                              std::stop_token) override {
    return std::optional<EdgeEvent>();
  }
  int opens = 0, closes = 0;
  Status open_result = OkStatus();
  std::string reported_model, reported_serial;
  bool slow_open = false;
  std::atomic<bool> opening{false};

 private:
  Status doOpen(std::stop_token cancel) override {
    ++opens;
    if (slow_open) {  // an initialisation that only ends when cancelled
      std::mutex m;
      std::condition_variable_any cv;
      std::unique_lock lock(m);
      opening = true;
      cv.wait(lock, cancel, [] { return false; });
      return error(absl::StatusCode::kAborted, "initialisation cancelled");
    }
    if (open_result.ok()) setIdentity(reported_model, reported_serial, "");
    return open_result;
  }
  void doClose() noexcept override { ++closes; }
};

TEST(DeviceBaseTest, OpenIsIdempotentAndCloseAlwaysReachesTheBackend) {
  CountingTrigger t;
  EXPECT_EQ(t.state(), DeviceState::Closed);
  ASSERT_TRUE(t.open().ok());
  ASSERT_TRUE(t.open().ok());
  EXPECT_EQ(t.opens, 1);
  EXPECT_EQ(t.state(), DeviceState::Ready);
  t.close();
  EXPECT_EQ(t.closes, 1);
  EXPECT_EQ(t.state(), DeviceState::Closed);
}

// `mvhsictl devices` and the manifest name the device that answered, not the one the config expected.
TEST(DeviceBaseTest, TheIdentityBecomesWhatTheOpenedDeviceReportedAndEmptyFieldsKeepTheConfiguredOnes) {
  CountingTrigger t;
  EXPECT_EQ(t.info().model, "");
  t.reported_model = "GPIO chip gpiochip0 (pinctrl-bcm2711)";
  ASSERT_TRUE(t.open().ok());
  EXPECT_EQ(t.info().model, "GPIO chip gpiochip0 (pinctrl-bcm2711)");
  EXPECT_EQ(t.info().serial, "");
  EXPECT_EQ(t.info().id, "trigger");
  EXPECT_EQ(t.info().backend, "test");
  t.close();
  t.reported_model = "";
  t.reported_serial = "SN 42";
  ASSERT_TRUE(t.open().ok());
  EXPECT_EQ(t.info().model, "GPIO chip gpiochip0 (pinctrl-bcm2711)");
  EXPECT_EQ(t.info().serial, "SN 42");
}

TEST(DeviceBaseTest, ErrorsCarryThePrefixAndAFailedReopenKeepsTheDisconnectedState) {
  CountingTrigger t;
  Status closed = t.setLine("x", true);
  EXPECT_EQ(closed.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(closed), HasSubstr("trigger (test): device is closed"));
  ASSERT_TRUE(t.open().ok());
  EXPECT_THAT(messageOf(t.pulse("x", std::chrono::milliseconds(1))),
              HasSubstr("trigger (test): chip vanished"));
  EXPECT_EQ(t.setLine("x", true).code(), absl::StatusCode::kUnavailable);
  t.open_result = absl::UnavailableError("trigger (test): no chip");
  EXPECT_FALSE(t.open().ok());
  EXPECT_EQ(t.state(), DeviceState::Disconnected);
  t.open_result = OkStatus();
  ASSERT_TRUE(t.open().ok());  // replugged
  EXPECT_TRUE(t.setLine("x", true).ok());
}

TEST(DeviceBaseTest, CloseCutsASlowOpenShortAndTheNextOpenIsNotCancelled) {
  CountingTrigger t;
  t.slow_open = true;
  Status opened;
  std::thread opener([&] { opened = t.open(); });
  while (!t.opening) std::this_thread::yield();
  t.close();
  opener.join();
  EXPECT_EQ(opened.code(), absl::StatusCode::kAborted);
  EXPECT_EQ(t.state(), DeviceState::Closed);
  t.slow_open = false;
  EXPECT_TRUE(t.open().ok());
}

TEST(DeviceBaseTest, TheObserverHearsEveryStateChangeWithItsReasonAndTransportCountersAdd) {
  CountingTrigger t;
  std::vector<std::string> heard;
  t.setStateObserver([&](const DeviceInfo& d, const StateChange& c) {
    heard.push_back(fmt::format("{}: {} -> {} ({})", d.id, toString(c.from), toString(c.to), c.reason));
  });
  ASSERT_TRUE(t.open().ok());
  ASSERT_TRUE(t.open().ok());  // no change, nothing heard
  (void)t.pulse("x", std::chrono::milliseconds(1));
  ASSERT_TRUE(t.open().ok());
  t.close();
  EXPECT_EQ(heard,
            (std::vector<std::string>{"trigger: closed -> ready ()", "trigger: ready -> disconnected ()",
                                      "trigger: disconnected -> ready ()", "trigger: ready -> closed ()"}));
  EXPECT_TRUE(t.transportStatistics().empty());
}

}  // namespace
}  // namespace mvhsi::drivers
