// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/operator_prompts.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;

TEST(OperatorPromptsTest, AskWaitsUntilTheOperatorAcknowledges) {
  OperatorPrompts prompts;
  std::atomic<uint64_t> announced{0};
  Status asked;
  std::thread capture([&] {
    asked = prompts.ask("C1", {OperatorActionKind::PlaceWhiteTile}, "place the white tile",
                        [&](const OperatorPrompt& p) { announced = p.id; }, {});
  });
  while (announced == 0) std::this_thread::yield();
  ASSERT_EQ(prompts.pending().size(), 1u);
  EXPECT_EQ(toString(prompts.pending()[0].action), "place_white_tile");
  EXPECT_EQ(prompts.acknowledge("C2", 0).status().code(), absl::StatusCode::kNotFound);  // another capture
  auto ack = prompts.acknowledge("", 0);  // the only one pending
  ASSERT_TRUE(ack.ok()) << ack.status();
  EXPECT_EQ(ack->owner, "C1");
  capture.join();
  EXPECT_TRUE(asked.ok());
  EXPECT_TRUE(prompts.pending().empty());
  EXPECT_EQ(prompts.acknowledge("C1", 0).status().code(), absl::StatusCode::kNotFound);
}

TEST(OperatorPromptsTest, ACancelledCaptureStopsWaitingAndSeveralPromptsNeedANamedOne) {
  OperatorPrompts prompts;
  std::stop_source abort;
  std::atomic<int> announced{0};
  Status a, b;
  std::thread first([&] {
    a = prompts.ask(
        "C1", {OperatorActionKind::CapLens}, "cap the lens", [&](const OperatorPrompt&) { ++announced; },
        abort.get_token());
  });
  std::thread second([&] {
    b = prompts.ask("C2", {OperatorActionKind::CapLens}, "cap the lens",
                    [&](const OperatorPrompt&) { ++announced; }, {});
  });
  while (announced < 2) std::this_thread::yield();
  EXPECT_THAT(messageOf(prompts.acknowledge("", 0).status()), HasSubstr("2 prompts are pending"));
  abort.request_stop();
  first.join();
  EXPECT_EQ(a.code(), absl::StatusCode::kAborted);
  ASSERT_TRUE(prompts.acknowledge("C2", 0).ok());
  second.join();
  EXPECT_TRUE(b.ok());
}

// A manual lamp's "switch it on" reaches the operator as a prompt of the running capture, `mvhsictl ack`
// answers it like any other; unanswered, the device's own deadline ends the wait.
TEST(DevicePrompterTest, ADeviceAsksThroughTheRoutedCaptureAndWaitsForTheAcknowledgement) {
  auto prompts = std::make_shared<OperatorPrompts>();
  DevicePrompter prompter(prompts);
  const drivers::OperatorRequest request{.device_id = "lamp", .instruction = "Switch the lamp ON."};
  EXPECT_EQ(prompter.ask(request, 1s, {}).code(), absl::StatusCode::kUnavailable);  // not routed yet
  std::atomic<uint64_t> announced{0};
  prompter.route([] { return std::string("C7"); },
                 [&](const OperatorPrompt& p) {
                   EXPECT_EQ(p.owner, "C7");
                   EXPECT_EQ(toString(p.action), "device:lamp");
                   EXPECT_EQ(p.text, "Switch the lamp ON.");
                   announced = p.id;
                 });
  Status asked;
  std::thread lamp([&] { asked = prompter.ask(request, 60s, {}); });
  while (announced == 0) std::this_thread::yield();
  ASSERT_TRUE(prompts->acknowledge("C7", 0).ok());
  lamp.join();
  EXPECT_TRUE(asked.ok()) << asked;
  const Status late = prompter.ask(request, 20ms, {});
  EXPECT_EQ(late.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_THAT(messageOf(late), HasSubstr("did not acknowledge \"Switch the lamp ON.\""));
  EXPECT_TRUE(prompts->pending().empty());  // withdrawn
}

}  // namespace
}  // namespace mvhsi::daemon
