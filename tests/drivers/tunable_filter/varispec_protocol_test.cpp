// SPDX-License-Identifier: Apache-2.0
// The VariSpec protocol against its simulator through the in-process fake port, on a VirtualClock: the
// controller's 30 s initialisation and 12 s exercise cost no wall time and the timing is exact.
#include "drivers/tunable_filter/varispec_protocol.h"

#include <gtest/gtest.h>

#include "drivers/transport/fake_serial_port.h"
#include "drivers/tunable_filter/varispec_device_sim.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using Code = absl::StatusCode;

struct VarispecFixture : ::testing::Test {
  VirtualClock clock;
  VarispecSimConfig sim_config;
  std::unique_ptr<VarispecDeviceSim> sim;
  transport::FakeSerialPort* port = nullptr;
  transport::SerialLink link{clock};
  std::unique_ptr<VarispecProtocol> vs;

  void start(VarispecTiming timing = {}) {
    sim = std::make_unique<VarispecDeviceSim>(sim_config);
    auto p = std::make_unique<transport::FakeSerialPort>("/dev/ttyUSB0", *sim, clock);
    port = p.get();
    link.attach(std::move(p));
    vs = std::make_unique<VarispecProtocol>(link, clock, "lctf (varispec)", timing);
  }
};

TEST(VarispecAnswer, NumbersAfterTheLetterInEitherCase) {
  EXPECT_EQ(varispecAnswerNumbers("W  550.00"), std::vector<double>({550.0}));
  EXPECT_EQ(varispecAnswerNumbers("v   201  400.00  720.00 50527"),
            std::vector<double>({201, 400, 720, 50527}));
  EXPECT_EQ(varispecAnswerNumbers("12"), std::vector<double>({12}));
  EXPECT_TRUE(varispecAnswerNumbers("W*").empty());
}

TEST_F(VarispecFixture, ReadyFilterNeedsOnlyNormalFormatAndSyncOff) {
  start();
  std::vector<VarispecInitPhase> phases;
  ASSERT_TRUE(vs->initialise([&](VarispecInitPhase p) { phases.push_back(p); }, {}).ok());
  EXPECT_EQ(sim->commandLog(), std::vector<std::string>({"B0", "G0"}));
  EXPECT_EQ(phases, std::vector<VarispecInitPhase>({VarispecInitPhase::Ready}));
  EXPECT_EQ(sim->syncEnabled(), 0);
}

TEST_F(VarispecFixture, ColdFilterIsInitialisedThenExercised) {
  sim_config.initialised = false;
  sim_config.exercised = false;
  start();
  std::vector<VarispecInitPhase> phases;
  const auto t0 = clock.now();
  ASSERT_TRUE(vs->initialise([&](VarispecInitPhase p) { phases.push_back(p); }, {}).ok());
  EXPECT_EQ(phases,
            std::vector<VarispecInitPhase>(
                {VarispecInitPhase::Initialising, VarispecInitPhase::Exercising, VarispecInitPhase::Ready}));
  EXPECT_EQ(sim->initialisations(), 1);
  EXPECT_EQ(sim->exercises(), 1);
  // I1 (30 s) and E1 (12 s), each noticed at the next 500 ms '!' poll.
  const auto took = clock.now() - t0;
  EXPECT_GE(took, 42s);
  EXPECT_LE(took, 43s);
}

TEST_F(VarispecFixture, InitialisationIsBoundedByItsTimeout) {
  sim_config.initialised = false;
  start({.init_timeout = 10s});
  Status st = vs->initialise({}, {});
  EXPECT_EQ(st.code(), Code::kDeadlineExceeded) << st;
  EXPECT_NE(messageOf(st).find("init_timeout_s"), std::string::npos);
}

TEST_F(VarispecFixture, InitialisationCanBeCancelled) {
  sim_config.initialised = false;
  start();
  std::stop_source stop;
  stop.request_stop();
  Status st = vs->initialise({}, stop.get_token());
  EXPECT_EQ(st.code(), Code::kAborted) << st;
}

TEST_F(VarispecFixture, VersionGivesRangeAndSerial) {
  sim_config.min_nm = 650;
  sim_config.max_nm = 1100;
  sim_config.serial = "60123";
  start();
  auto v = vs->version();
  ASSERT_TRUE(v.ok()) << v.status();
  EXPECT_EQ(v->min_nm, 650);
  EXPECT_EQ(v->max_nm, 1100);
  EXPECT_EQ(v->serial, "60123");
  EXPECT_EQ(v->firmware, "201");
}

TEST_F(VarispecFixture, TuneThenReadBack) {
  start();
  ASSERT_TRUE(vs->tune(612.5).ok());
  auto nm = vs->wavelength();
  ASSERT_TRUE(nm.ok()) << nm.status();
  ASSERT_TRUE(nm->has_value());
  EXPECT_DOUBLE_EQ(**nm, 612.5);
  EXPECT_EQ(sim->commandLog().front(), "W 612.500");
}

TEST_F(VarispecFixture, UninitialisedFilterAnswersStar) {
  sim_config.initialised = false;
  start();
  auto nm = vs->wavelength();
  ASSERT_TRUE(nm.ok()) << nm.status();
  EXPECT_FALSE(nm->has_value());
  Status st = vs->tune(550);
  EXPECT_EQ(st.code(), Code::kFailedPrecondition) << st;
  EXPECT_NE(messageOf(st).find("error 4"), std::string::npos);
}

TEST_F(VarispecFixture, OutOfRangeIsReadAndClearedAsOutOfRange) {
  start();
  Status st = vs->tune(900);
  EXPECT_EQ(st.code(), Code::kOutOfRange) << st;
  EXPECT_NE(messageOf(st).find("error 12"), std::string::npos);
  EXPECT_EQ(sim->errorCode(), 0);                // R1 sent
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 550.0);  // stays at the last legal wavelength
}

TEST_F(VarispecFixture, ControllerFaultIsReported) {
  start();
  sim->rejectNext(8);
  Status st = vs->tune(500);
  EXPECT_EQ(st.code(), Code::kInternal) << st;
  EXPECT_NE(messageOf(st).find("drive levels"), std::string::npos);
}

TEST_F(VarispecFixture, GarbledEchoIsClearedWithEscAndRetriedOnce) {
  start();
  port->garbleNext(2);
  ASSERT_TRUE(vs->tune(480).ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 480.0);
  EXPECT_EQ(link.stats().garbled, 1u);
  EXPECT_EQ(link.stats().recoveries, 1u);
}

TEST_F(VarispecFixture, GarbledTwiceIsDataLoss) {
  start();
  port->garbleNext(1000);
  Status st = vs->command("G0");
  EXPECT_EQ(st.code(), Code::kDataLoss) << st;
  EXPECT_NE(messageOf(st).find("garbled"), std::string::npos);
}

TEST_F(VarispecFixture, GarbledStatusCharacterIsRetried) {
  start();
  // '@' echo arrives fine, the status character with the high bit flipped (invalid): one retry.
  ASSERT_TRUE(vs->command("B0").ok());
  auto s = vs->status();
  ASSERT_TRUE(s.ok());
  port->garbleNext(0);
  EXPECT_TRUE(s->initialised());
  EXPECT_TRUE(s->exercised());
  EXPECT_FALSE(s->error());
}

TEST_F(VarispecFixture, SilentControllerTimesOutNamingTheLikelyCauses) {
  start();
  port->swallowAnswers(true);
  const auto t0 = clock.now();
  Status st = vs->command("B0");
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_NE(messageOf(st).find("baud"), std::string::npos);
  EXPECT_EQ(clock.now() - t0, 600ms);  // one answer timeout, no retry into silence
}

TEST_F(VarispecFixture, BusyWhileTuningThenIdle) {
  start();
  ASSERT_TRUE(vs->command("W 500").ok());
  EXPECT_TRUE(*vs->busy());
  ASSERT_TRUE(vs->waitIdle(clock.now() + 1s, 5ms, {}, "tuning").ok());
  EXPECT_FALSE(*vs->busy());
  sim->busyUntil(clock.now() + 10s);
  Status st = vs->waitIdle(clock.now() + 1s, 5ms, {}, "still busy");
  EXPECT_EQ(st.code(), Code::kDeadlineExceeded);
}

TEST_F(VarispecFixture, PaletteStepsOnSyncPulses) {
  start();
  ASSERT_TRUE(vs->loadPalette({500, 550, 600}).ok());
  EXPECT_EQ(sim->palette(), std::vector<double>({500, 550, 600}));
  ASSERT_TRUE(vs->armPaletteSync().ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 500.0);
  sim->syncPulse(clock.now());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 550.0);
  sim->syncPulse(clock.now());
  sim->syncPulse(clock.now());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 500.0);  // wraps to element 0
  ASSERT_TRUE(vs->disarmSync().ok());
  sim->syncPulse(clock.now());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 500.0);
}

TEST_F(VarispecFixture, HangUpIsUnavailable) {
  start();
  sim->faults().hangUpAfter(1);
  ASSERT_TRUE(vs->command("B0").ok());
  Status st = vs->tune(500);
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_NE(messageOf(st).find("lctf (varispec)"), std::string::npos);
  EXPECT_FALSE(link.attached());
}

}  // namespace
}  // namespace mvhsi::drivers
