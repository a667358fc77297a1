// SPDX-License-Identifier: Apache-2.0
// The Cornerstone protocol against its simulator through the in-process fake port, on a VirtualClock.
#include "drivers/light_source/cornerstone_protocol.h"

#include <gtest/gtest.h>

#include "drivers/light_source/cornerstone_device_sim.h"
#include "drivers/transport/fake_serial_port.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using Code = absl::StatusCode;

struct CornerstoneFixture : ::testing::TestWithParam<bool> {
  VirtualClock clock;
  CornerstoneSimConfig sim_config;
  std::unique_ptr<CornerstoneDeviceSim> sim;
  transport::FakeSerialPort* port = nullptr;
  transport::SerialLink link{clock};
  std::unique_ptr<CornerstoneProtocol> cs;

  void start(CornerstoneTiming timing = {}) {
    sim = std::make_unique<CornerstoneDeviceSim>(sim_config);
    auto p = std::make_unique<transport::FakeSerialPort>("/dev/ttyS0", *sim, clock);
    port = p.get();
    link.attach(std::move(p));
    cs = std::make_unique<CornerstoneProtocol>(link, clock, "ol490 (cornerstone)", timing, GetParam());
    auto info = cs->synchronise(clock.now() + 10s, {});
    ASSERT_TRUE(info.ok()) << info.status();
    EXPECT_EQ(*info, "Cornerstone 260 (simulated) v1.0");
  }
};

TEST_P(CornerstoneFixture, HandshakeQueriesAndCommands) {
  start();
  EXPECT_TRUE(sim->handshake());
  EXPECT_DOUBLE_EQ(*cs->wavelength(), 500.0);
  EXPECT_FALSE(*cs->shutterOpen());
  ASSERT_TRUE(cs->command("SHUTTER O").ok());
  EXPECT_TRUE(sim->shutterOpen());
  EXPECT_TRUE(*cs->shutterOpen());
  EXPECT_EQ(*cs->query("INFO?"), "Cornerstone 260 (simulated) v1.0");
}

TEST_P(CornerstoneFixture, MoveReportsItsArrival) {
  start();
  const auto t0 = clock.now();
  ASSERT_TRUE(cs->start("GOWAVE 600.000").ok());
  EXPECT_TRUE(cs->pending());
  EXPECT_LT(clock.now() - t0, 50ms);  // start() returns once the echo is back
  ASSERT_TRUE(cs->finish(clock.now() + 10s, {}).ok());
  EXPECT_FALSE(cs->pending());
  // 150 ms + 1 ms per nm for 100 nm, plus the answer delay; seen at a 100 ms slice at worst.
  EXPECT_GE(clock.now() - t0, 250ms);
  EXPECT_LE(clock.now() - t0, 400ms);
  EXPECT_DOUBLE_EQ(*cs->wavelength(), 600.0);
}

TEST_P(CornerstoneFixture, MoveTimeoutAndCancel) {
  sim_config.move_ms_per_nm = 100;  // 10 s for 100 nm
  start();
  ASSERT_TRUE(cs->start("GOWAVE 600.000").ok());
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(cs->finish(clock.now() + 60s, stop.get_token()).code(), Code::kAborted);
  EXPECT_TRUE(cs->pending());
  Status st = cs->finish(clock.now() + 1s, {});
  EXPECT_EQ(st.code(), Code::kDeadlineExceeded) << st;
  EXPECT_NE(messageOf(st).find("move_timeout_s"), std::string::npos);
  ASSERT_TRUE(cs->finish(clock.now() + 20s, {}).ok());
}

TEST_P(CornerstoneFixture, DestinationNotAllowedIsOutOfRange) {
  start();
  ASSERT_TRUE(cs->start("GOWAVE 2000.000").ok());
  Status st = cs->finish(clock.now() + 10s, {});
  EXPECT_EQ(st.code(), Code::kOutOfRange) << st;
  EXPECT_NE(messageOf(st).find("error 3"), std::string::npos);
  // The error was read (and so cleared): the next statement is clean.
  EXPECT_TRUE(cs->command("SHUTTER C").ok());
}

TEST_P(CornerstoneFixture, ErrorRepliesAreMapped) {
  start();
  sim->rejectNext(2);
  EXPECT_EQ(cs->command("SHUTTER O").code(), Code::kInvalidArgument);
  sim->rejectNext(8);
  Status st = cs->command("SHUTTER O");
  EXPECT_EQ(st.code(), Code::kInternal);
  EXPECT_NE(messageOf(st).find("home"), std::string::npos);
  sim->rejectNext(7);  // already there: nothing to do
  EXPECT_TRUE(cs->command("SHUTTER O").ok());
  EXPECT_EQ(cs->command("FILTER 2").code(), Code::kFailedPrecondition);  // no filter wheel
  sim->rejectNext(2);
  EXPECT_EQ(cs->query("WAVE?").status().code(), Code::kInvalidArgument);
}

TEST_P(CornerstoneFixture, GarbledEchoThatWasUnderstoodIsFine) {
  start();
  port->garbleNext(2);
  ASSERT_TRUE(cs->command("SHUTTER O").ok());
  EXPECT_TRUE(sim->shutterOpen());
  EXPECT_EQ(link.stats().garbled, 1u);
}

TEST_P(CornerstoneFixture, GarbledStatementIsSentOnceMore) {
  start();
  port->garbleNext(1);  // the echo looks wrong …
  sim->rejectNext(1);   // … because the monochromator did not understand it
  ASSERT_TRUE(cs->command("SHUTTER O").ok());
  EXPECT_TRUE(sim->shutterOpen());
  EXPECT_EQ(link.stats().recoveries, 1u);
}

TEST_P(CornerstoneFixture, SilenceNamesTheLikelyCauses) {
  start();
  port->swallowAnswers(true);
  Status st = cs->command("SHUTTER O");
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_NE(messageOf(st).find("9600"), std::string::npos);
}

TEST_P(CornerstoneFixture, HangUpMidMoveIsUnavailable) {
  start();
  ASSERT_TRUE(cs->start("GOWAVE 700.000").ok());
  port->hangUp();
  EXPECT_EQ(cs->finish(clock.now() + 10s, {}).code(), Code::kUnavailable);
}

INSTANTIATE_TEST_SUITE_P(Terminators, CornerstoneFixture, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "CrLf" : "Lf"; });

}  // namespace
}  // namespace mvhsi::drivers
