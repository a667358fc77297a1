// SPDX-License-Identifier: Apache-2.0
// ManualLamp: each switch is asked of the operator and counts only once acknowledged; an unanswered prompt
// times out or is cancelled, and the lamp keeps its last acknowledged state.
#include "drivers/light_source/manual_lamp.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

// Answers every prompt with `answer` after `takes` of the clock, recording what was asked.
class ScriptedOperator final : public OperatorPrompter {
 public:
  explicit ScriptedOperator(VirtualClock& clock) : clock_(clock) {}
  Status ask(const OperatorRequest& request, std::optional<std::chrono::nanoseconds> timeout,
             std::stop_token cancel) override {
    asked.push_back(request);
    timeouts.push_back(timeout);
    if (cancel.stop_requested()) return absl::AbortedError("prompt cancelled");
    clock_.advance(takes);
    return answer;
  }
  Status answer = OkStatus();
  std::chrono::nanoseconds takes{0};
  std::vector<OperatorRequest> asked;
  std::vector<std::optional<std::chrono::nanoseconds>> timeouts;

 private:
  VirtualClock& clock_;
};

class ManualLampTest : public ::testing::Test {
 protected:
  ManualLampTest() : operator_(std::make_shared<ScriptedOperator>(clock_)) {
    config_.name = "the halogen ring light";
    config_.warmup_ms = 800;
  }
  VirtualClock clock_;
  std::shared_ptr<ScriptedOperator> operator_;
  ManualLampConfig config_;
};

TEST_F(ManualLampTest, SwitchingAsksTheOperatorAndWaitsForWarmUp) {
  ManualLamp lamp(config_, operator_, clock_);
  ASSERT_TRUE(lamp.open().ok());
  ASSERT_TRUE(lamp.setOutput(true).ok());
  EXPECT_FALSE(*lamp.outputOn());  // not yet acknowledged
  EXPECT_TRUE(std::get<bool>(*lamp.properties().get("awaiting_operator")));
  const auto t0 = clock_.now();
  ASSERT_TRUE(lamp.waitSettled(60s).ok());
  ASSERT_EQ(operator_->asked.size(), 1u);
  EXPECT_EQ(operator_->asked[0].device_id, "lamp");
  EXPECT_EQ(operator_->asked[0].instruction, "Switch the halogen ring light ON, then acknowledge.");
  EXPECT_EQ(operator_->timeouts[0], std::nullopt);  // the operator has as long as it takes
  EXPECT_EQ(clock_.now() - t0, 800ms);
  EXPECT_TRUE(*lamp.outputOn());
  EXPECT_FALSE(std::get<bool>(*lamp.properties().get("awaiting_operator")));
  // Already on: nothing to ask.
  ASSERT_TRUE(lamp.setOutput(true).ok());
  ASSERT_TRUE(lamp.waitSettled(1s).ok());
  EXPECT_EQ(operator_->asked.size(), 1u);
  ASSERT_TRUE(lamp.setOutput(false).ok());
  ASSERT_TRUE(lamp.waitSettled(1s).ok());
  EXPECT_EQ(operator_->asked.back().instruction, "Switch the halogen ring light OFF, then acknowledge.");
  EXPECT_FALSE(*lamp.outputOn());
}

TEST_F(ManualLampTest, AnOperatorSlowerThanTheSettleTimeoutStillSwitchesTheLamp) {
  ManualLamp lamp(config_, operator_, clock_);
  ASSERT_TRUE(lamp.open().ok());
  operator_->takes = 90s;  // walked over to the lamp
  ASSERT_TRUE(lamp.setOutput(true).ok());
  const auto t0 = clock_.now();
  // The settle timeout covers the warm-up after the acknowledgement, not the person.
  ASSERT_TRUE(lamp.waitSettled(1s).ok());
  EXPECT_EQ(clock_.now() - t0, 90s + 800ms);
  EXPECT_TRUE(*lamp.outputOn());
}

TEST_F(ManualLampTest, AConfiguredOperatorTimeoutIsWhatThePromptWaits) {
  config_.operator_timeout_s = 120;
  ManualLamp lamp(config_, operator_, clock_);
  ASSERT_TRUE(lamp.open().ok());
  ASSERT_TRUE(lamp.setOutput(true).ok());
  ASSERT_TRUE(lamp.waitSettled(5s).ok());
  ASSERT_EQ(operator_->timeouts.size(), 1u);
  EXPECT_EQ(operator_->timeouts[0], std::chrono::nanoseconds(120s));
}

TEST_F(ManualLampTest, AnUnansweredPromptKeepsTheLastState) {
  ManualLamp lamp(config_, operator_, clock_);
  ASSERT_TRUE(lamp.open().ok());
  operator_->answer = absl::DeadlineExceededError("no acknowledgement within 60 s");  // operator_timeout_s
  ASSERT_TRUE(lamp.setOutput(true).ok());
  Status st = lamp.waitSettled(60s);
  EXPECT_EQ(st.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_THAT(messageOf(st),
              HasSubstr("lamp (manual): waiting for the operator to switch the halogen ring light on"));
  EXPECT_FALSE(*lamp.outputOn());
  operator_->answer = OkStatus();  // asked again on the next wait
  ASSERT_TRUE(lamp.waitSettled(60s).ok());
  EXPECT_TRUE(*lamp.outputOn());
  EXPECT_EQ(operator_->asked.size(), 2u);
}

TEST_F(ManualLampTest, CancelIsAborted) {
  ManualLamp lamp(config_, operator_, clock_);
  ASSERT_TRUE(lamp.open().ok());
  ASSERT_TRUE(lamp.setOutput(true).ok());
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(lamp.waitSettled(60s, stop.get_token()).code(), absl::StatusCode::kAborted);
}

TEST_F(ManualLampTest, WithoutAnOperatorChannelOpenFails) {
  ManualLamp lamp(config_, nullptr, clock_);
  Status st = lamp.open();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(st), HasSubstr("needs a way to ask the operator"));
}

}  // namespace
}  // namespace mvhsi::drivers
