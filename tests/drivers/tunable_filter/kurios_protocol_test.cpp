// SPDX-License-Identifier: Apache-2.0
// The Kurios protocol against its simulator through the in-process fake port, on a VirtualClock.
#include "drivers/tunable_filter/kurios_protocol.h"

#include <gtest/gtest.h>

#include "drivers/transport/fake_serial_port.h"
#include "drivers/tunable_filter/kurios_device_sim.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using Code = absl::StatusCode;

struct KuriosFixture : ::testing::Test {
  VirtualClock clock;
  KuriosSimConfig sim_config;
  std::unique_ptr<KuriosDeviceSim> sim;
  transport::FakeSerialPort* port = nullptr;
  transport::SerialLink link{clock};
  std::unique_ptr<KuriosProtocol> k;

  // `powered_for`: how long the controller has been on when the host connects.
  void start(Clock::Duration powered_for = 1h, KuriosTiming timing = {}) {
    sim = std::make_unique<KuriosDeviceSim>(sim_config, clock.now());
    clock.advance(powered_for);
    auto p = std::make_unique<transport::FakeSerialPort>("/dev/ttyACM0", *sim, clock);
    port = p.get();
    link.attach(std::move(p));
    k = std::make_unique<KuriosProtocol>(link, clock, "lctf (kurios)", timing);
  }
};

TEST_F(KuriosFixture, IdentifiesTheControllerAndItsRange) {
  start();
  auto id = k->identify();
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_EQ(id->model, "KURIOS-VB1");
  EXPECT_EQ(id->head_serial, "M00412345");
  EXPECT_EQ(id->firmware, "1.2");
  auto r = k->range();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->first, 420.0);
  EXPECT_EQ(r->second, 730.0);
}

TEST_F(KuriosFixture, WaitsThroughInitialisingAndWarmingUp) {
  start(0s);
  std::vector<KuriosState> seen;
  const auto t0 = clock.now();
  ASSERT_TRUE(k->waitReady([&](KuriosState s) { seen.push_back(s); }, {}).ok());
  EXPECT_EQ(seen, std::vector<KuriosState>(
                      {KuriosState::Initialising, KuriosState::WarmingUp, KuriosState::Ready}));
  EXPECT_GE(clock.now() - t0, 12s);  // 2 s initialising + 10 s warming up
  EXPECT_LE(clock.now() - t0, 13s);
}

TEST_F(KuriosFixture, WarmUpIsBoundedAndCancellable) {
  start(0s, {.ready_timeout = 5s});
  Status st = k->waitReady({}, {});
  EXPECT_EQ(st.code(), Code::kDeadlineExceeded) << st;
  EXPECT_NE(messageOf(st).find("warming up"), std::string::npos);
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(k->waitReady({}, stop.get_token()).code(), Code::kAborted);
}

TEST_F(KuriosFixture, TuneAndReadBackAtThreeDecimals) {
  start();
  ASSERT_TRUE(k->tune(612.25).ok());
  EXPECT_EQ(sim->commandLog().back(), "WL=612.250");
  EXPECT_DOUBLE_EQ(*k->wavelength(), 612.25);
  EXPECT_DOUBLE_EQ(*k->temperature(), 37.0);
}

TEST_F(KuriosFixture, UnknownCommandIsCmdNotDefined) {
  start();
  sim->rejectNext();
  Status st = k->tune(500);
  EXPECT_EQ(st.code(), Code::kInternal) << st;
  EXPECT_NE(messageOf(st).find("CMD_NOT_DEFINED"), std::string::npos);
  // The next exchange is unaffected: every answer was read up to its prompt.
  EXPECT_TRUE(k->tune(500).ok());
}

TEST_F(KuriosFixture, RefusedArgumentIsInvalidArgument) {
  start();
  Status st = k->set("WL", "900.000");
  EXPECT_EQ(st.code(), Code::kInvalidArgument) << st;
}

TEST_F(KuriosFixture, GarbledAnswerIsRetriedOnce) {
  start();
  port->garbleNext(3);
  auto nm = k->wavelength();
  ASSERT_TRUE(nm.ok()) << nm.status();
  EXPECT_DOUBLE_EQ(*nm, 550.0);
  EXPECT_GE(link.stats().garbled, 1u);
  port->garbleNext(100000);
  EXPECT_EQ(k->wavelength().status().code(), Code::kDataLoss);
}

TEST_F(KuriosFixture, SilenceNamesTheBaudRate) {
  start();
  port->swallowAnswers(true);
  Status st = k->tune(500);
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_NE(messageOf(st).find("115200"), std::string::npos);
}

TEST_F(KuriosFixture, SequenceStepsOnExternalTrigger) {
  start();
  ASSERT_TRUE(k->loadSequence({500, 550, 600}, 50, KuriosBandwidth::Narrow).ok());
  EXPECT_EQ(sim->sequence(), std::vector<double>({500, 550, 600}));
  ASSERT_TRUE(k->setOutputMode(KuriosOutputMode::SequenceExternal).ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 500.0);
  sim->triggerPulse(clock.now());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 550.0);
  EXPECT_EQ(sim->bandwidth(), 8);
  ASSERT_TRUE(k->setOutputMode(KuriosOutputMode::Manual).ok());
  sim->triggerPulse(clock.now());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 550.0);
  // A shorter sequence replaces a longer one entirely (DS=0 first).
  ASSERT_TRUE(k->loadSequence({700}, 50, KuriosBandwidth::Wide).ok());
  EXPECT_EQ(sim->sequence(), std::vector<double>({700}));
}

TEST_F(KuriosFixture, HangUpIsUnavailable) {
  start();
  sim->faults().hangUpAfter(0);
  Status st = k->tune(500);
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
}

}  // namespace
}  // namespace mvhsi::drivers
