// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/serial_link.h"

#include <gtest/gtest.h>

#include "drivers/transport/fake_serial_port.h"
#include "drivers/transport/serial_device_sim.h"

namespace mvhsi::drivers::transport {
namespace {

using namespace std::chrono_literals;

// Answers each write with a canned reply after `delay`.
class CannedPeer final : public SerialDeviceSim {
 public:
  std::string reply;
  Clock::Duration delay = 0ms;
  std::vector<std::string> received;

 protected:
  void onBytes(std::string_view bytes, Clock::TimePoint now) override {
    received.emplace_back(bytes);
    if (!commandArrived()) return;
    emit(reply, now + delay);
  }
  void advance(Clock::TimePoint) override {}
  std::optional<Clock::TimePoint> nextInternalEventAt() const override { return std::nullopt; }
};

struct LinkFixture : ::testing::Test {
  VirtualClock clock;
  CannedPeer peer;
  SerialLink link{clock};
  FakeSerialPort* port = nullptr;
  void SetUp() override {
    auto p = std::make_unique<FakeSerialPort>("/dev/ttyFAKE0", peer, clock);
    port = p.get();
    link.attach(std::move(p));
  }
};

TEST_F(LinkFixture, ReadsLinesSkippingEmptyOnesOfCrLfPairs) {
  peer.reply = "WAVE?\n500.000\r\n00\r\n";
  ASSERT_TRUE(link.write("WAVE?\n").ok());
  EXPECT_EQ(*link.readLine("\r\n", 100ms), "WAVE?");
  EXPECT_EQ(*link.readLine("\r\n", 100ms), "500.000");
  EXPECT_EQ(*link.readLine("\r\n", 100ms), "00");
  EXPECT_EQ(link.stats().bytes_written, 6u);
  EXPECT_EQ(link.stats().bytes_read, peer.reply.size());
}

TEST_F(LinkFixture, WaitsForALateAnswerOnTheClock) {
  peer.reply = "OK\r";
  peer.delay = 250ms;
  ASSERT_TRUE(link.write("X\r").ok());
  const auto start = clock.now();
  EXPECT_EQ(*link.readLine("\r", 1s), "OK");
  EXPECT_EQ(clock.now() - start, 250ms);
}

TEST_F(LinkFixture, TimeoutSaysWhatArrived) {
  peer.reply = "W 55";  // no line end
  ASSERT_TRUE(link.write("W?\r").ok());
  const auto start = clock.now();
  auto line = link.readLine("\r", 600ms);
  EXPECT_EQ(line.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_NE(messageOf(line.status()).find("received 'W 55'"), std::string::npos) << line.status();
  EXPECT_EQ(clock.now() - start, 600ms);
  EXPECT_EQ(link.buffered(), "W 55");
  EXPECT_EQ(link.stats().timeouts, 1u);
}

TEST_F(LinkFixture, ReadsUpToAMarker) {
  peer.reply = "WL=550.000\r>";
  ASSERT_TRUE(link.write("WL?\r").ok());
  EXPECT_EQ(*link.readUntil(">", 100ms), "WL=550.000\r");
}

TEST_F(LinkFixture, EndlessNoiseIsDataLossNotAHang) {
  peer.reply = std::string(SerialLink::kMaxAnswerBytes + 10, 'x');
  ASSERT_TRUE(link.write("?\r").ok());
  auto line = link.readLine("\r", 1s);
  EXPECT_EQ(line.status().code(), absl::StatusCode::kDataLoss) << line.status();
  EXPECT_NE(messageOf(line.status()).find("baud"), std::string::npos);
}

TEST_F(LinkFixture, GarbledBytesArriveWithTheHighBitFlipped) {
  peer.reply = "AB\r";
  port->garbleNext(1);
  ASSERT_TRUE(link.write("?\r").ok());
  EXPECT_EQ(*link.readLine("\r", 100ms),
            "\xc1"
            "B");
  EXPECT_EQ(printable("\xc1"
                      "B\r"),
            "\\xc1B\\r");
}

TEST_F(LinkFixture, SwallowedAnswersTimeOut) {
  peer.reply = "OK\r";
  port->swallowAnswers(true);
  ASSERT_TRUE(link.write("?\r").ok());
  EXPECT_EQ(link.readLine("\r", 100ms).status().code(), absl::StatusCode::kDeadlineExceeded);
}

TEST_F(LinkFixture, HangUpIsUnavailableAndDropsThePort) {
  peer.reply = "OK\r";
  port->hangUp();
  Status st = link.write("?\r");
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
  EXPECT_FALSE(link.attached());
  // Every later call fails at once, without waiting.
  const auto start = clock.now();
  EXPECT_EQ(link.readLine("\r", 1s).status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(clock.now(), start);
}

TEST_F(LinkFixture, PeerHangUpAfterCommandsCutsTheLine) {
  peer.reply = "OK\r";
  peer.faults().hangUpAfter(1);
  ASSERT_TRUE(link.write("A\r").ok());
  EXPECT_EQ(*link.readLine("\r", 100ms), "OK");
  ASSERT_TRUE(link.write("B\r").ok());  // the device hangs up instead of answering
  EXPECT_EQ(link.readLine("\r", 100ms).status().code(), absl::StatusCode::kUnavailable);
  peer.faults().replug();
  EXPECT_FALSE(peer.hungUp());
}

TEST_F(LinkFixture, ClearInputDropsStragglers) {
  peer.reply = "junk";
  peer.delay = 10ms;
  ASSERT_TRUE(link.write("?").ok());
  ASSERT_TRUE(link.clearInput(30ms).ok());
  EXPECT_TRUE(link.buffered().empty());
  peer.reply = "OK\r";
  peer.delay = 0ms;
  ASSERT_TRUE(link.write("?").ok());
  EXPECT_EQ(*link.readLine("\r", 100ms), "OK");
}

TEST(FakeOpener, OpensOnlyItsPathAndOnlyWhilePlugged) {
  VirtualClock clock;
  CannedPeer peer;
  std::atomic<bool> plugged{true};
  SerialPortOpener open = fakeOpener("/dev/ttyUSB0", peer, clock, &plugged);
  EXPECT_TRUE(open("/dev/ttyUSB0", {}).ok());
  EXPECT_EQ(open("/dev/ttyUSB1", {}).status().code(), absl::StatusCode::kNotFound);
  plugged = false;
  EXPECT_EQ(open("/dev/ttyUSB0", {}).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace mvhsi::drivers::transport
