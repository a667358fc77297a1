// SPDX-License-Identifier: Apache-2.0
// The termios port against a pseudo-terminal served by PtyDeviceHost (real kernel tty, real time).
#include "drivers/transport/termios_serial_port.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "drivers/transport/pty_device_host.h"
#include "drivers/transport/serial_device_sim.h"

namespace mvhsi::drivers::transport {
namespace {

using namespace std::chrono_literals;
using Code = absl::StatusCode;

// Echoes every byte back.
class EchoPeer final : public SerialDeviceSim {
 protected:
  void onBytes(std::string_view bytes, Clock::TimePoint now) override { emit(std::string(bytes), now); }
  void advance(Clock::TimePoint) override {}
  std::optional<Clock::TimePoint> nextInternalEventAt() const override { return std::nullopt; }
};

std::string readAll(SerialPort& port, size_t n) {
  std::string got;
  while (got.size() < n) {
    auto some = port.readSome(2s);
    if (!some.ok()) break;
    got += *some;
  }
  return got;
}

struct PtyFixture : ::testing::Test {
  SteadyClock clock;
  EchoPeer peer;
  std::filesystem::path dir;
  std::unique_ptr<PtyDeviceHost> host;
  void SetUp() override {
    dir =
        std::filesystem::temp_directory_path() / fmt::format("mvhsi-pty-{}-{}", ::getpid(), uintptr_t(this));
    std::filesystem::create_directories(dir);
    auto h = PtyDeviceHost::start(peer, clock, (dir / "ttyECHO").string());
    ASSERT_TRUE(h.ok()) << h.status();
    host = std::move(*h);
  }
  void TearDown() override {
    host.reset();
    std::filesystem::remove_all(dir);
  }
};

TEST_F(PtyFixture, RawRoundTripKeepsEveryByte) {
  auto port = openTermiosPort(host->path(), {.baud = 115200});
  ASSERT_TRUE(port.ok()) << port.status();
  // CR must not become LF (ICRNL), ^C and ^S/^Q must pass (no signals, no XON/XOFF), 0xff must pass.
  const std::string bytes = "W 550.000\r\x03\x11\x13\xff\n";
  ASSERT_TRUE((*port)->write(bytes).ok());
  EXPECT_EQ(readAll(**port, bytes.size()), bytes);
}

TEST_F(PtyFixture, SilenceIsDeadlineExceeded) {
  auto port = openTermiosPort(host->path(), {});
  ASSERT_TRUE(port.ok()) << port.status();
  auto got = (*port)->readSome(30ms);
  EXPECT_EQ(got.status().code(), Code::kDeadlineExceeded) << got.status();
  EXPECT_FALSE((*port)->hungUp());
}

TEST_F(PtyFixture, HangUpIsUnavailableForGoodThenReplugWorks) {
  const std::string path = host->path();
  auto port = openTermiosPort(path, {});
  ASSERT_TRUE(port.ok()) << port.status();
  host->hangUp();
  auto got = (*port)->readSome(2s);
  EXPECT_EQ(got.status().code(), Code::kUnavailable) << got.status();
  EXPECT_NE(messageOf(got.status()).find("hung up"), std::string::npos);
  EXPECT_TRUE((*port)->hungUp());
  EXPECT_EQ((*port)->write("x").code(), Code::kUnavailable);
  port->reset();
  // The pty is gone, so is the device behind the link.
  EXPECT_EQ(openTermiosPort(path, {}).status().code(), Code::kNotFound);
  ASSERT_TRUE(host->replug().ok());
  auto again = openTermiosPort(path, {});
  ASSERT_TRUE(again.ok()) << again.status();
  ASSERT_TRUE((*again)->write("ok").ok());
  EXPECT_EQ(readAll(**again, 2), "ok");
}

TEST_F(PtyFixture, DiscardInputDropsUnreadAnswers) {
  auto port = openTermiosPort(host->path(), {});
  ASSERT_TRUE(port.ok()) << port.status();
  ASSERT_TRUE((*port)->write("stale").ok());
  EXPECT_EQ(readAll(**port, 1).size() >= 1, true);  // the echo has started to arrive
  ASSERT_TRUE((*port)->discardInput().ok());
  ASSERT_TRUE((*port)->write("new").ok());
  std::string got = readAll(**port, 3);
  EXPECT_EQ(got.substr(got.size() - 3), "new");
}

TEST(TermiosOpen, MissingDeviceNamesTheKeyToFix) {
  auto port = openTermiosPort("/dev/ttyUSB-no-such-device", {});
  EXPECT_EQ(port.status().code(), Code::kNotFound);
  EXPECT_NE(messageOf(port.status()).find("/dev/ttyUSB-no-such-device"), std::string::npos);
  EXPECT_NE(messageOf(port.status()).find("`port`"), std::string::npos);
}

TEST(TermiosOpen, NotATtyIsInvalidArgument) {
  const auto file = std::filesystem::temp_directory_path() / fmt::format("mvhsi-not-a-tty-{}", ::getpid());
  std::ofstream(file) << "x";
  auto port = openTermiosPort(file.string(), {});
  EXPECT_EQ(port.status().code(), Code::kInvalidArgument) << port.status();
  EXPECT_NE(messageOf(port.status()).find("not a serial device"), std::string::npos);
  std::filesystem::remove(file);
  EXPECT_EQ(openTermiosPort("/dev/null", {}).status().code(), Code::kInvalidArgument);
}

TEST(TermiosOpen, UnsupportedBaudIsInvalidArgument) {
  auto port = openTermiosPort("/dev/null", {.baud = 12345});
  EXPECT_EQ(port.status().code(), Code::kInvalidArgument);
  EXPECT_NE(messageOf(port.status()).find("12345"), std::string::npos);
  EXPECT_TRUE(supportedBaud(9600));
  EXPECT_TRUE(supportedBaud(115200));
  EXPECT_FALSE(supportedBaud(12345));
}

}  // namespace
}  // namespace mvhsi::drivers::transport
