// SPDX-License-Identifier: Apache-2.0
// The VariSpec backend against its simulator through the in-process fake port on a VirtualClock: the
// controller's own timing (I1 30 s, E1 12 s, settle) is checked exactly, in zero wall time.
#include "drivers/tunable_filter/varispec_tunable_filter.h"

#include <gtest/gtest.h>

#include "drivers/transport/fake_serial_port.h"
#include "drivers/tunable_filter/varispec_device_sim.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using Code = absl::StatusCode;

struct VarispecBackend : ::testing::Test {
  VirtualClock clock;
  VarispecSimConfig sim_config;
  std::unique_ptr<VarispecDeviceSim> sim;
  std::atomic<bool> plugged{true};
  VarispecConfig config;
  std::unique_ptr<VarispecTunableFilter> lctf;

  void make() {
    sim = std::make_unique<VarispecDeviceSim>(sim_config);
    config.endpoint.port = "/dev/ttyUSB0";
    config.endpoint.port_where = "rig.yaml:14: devices.lctf.port";
    lctf = std::make_unique<VarispecTunableFilter>(
        config, clock, transport::fakeOpener("/dev/ttyUSB0", *sim, clock, &plugged));
  }
  int64_t property(const std::string& name) { return std::get<int64_t>(*lctf->properties().get(name)); }
};

TEST_F(VarispecBackend, OpenTakesRangeAndSerialFromTheController) {
  sim_config.min_nm = 650;
  sim_config.max_nm = 1100;
  make();
  EXPECT_EQ(lctf->range().max_nm, 720);  // the config's until open
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_EQ(lctf->state(), DeviceState::Ready);
  EXPECT_EQ(lctf->range().min_nm, 650);
  EXPECT_EQ(lctf->range().max_nm, 1100);
  EXPECT_EQ(std::get<std::string>(*lctf->properties().get("device_serial")), "50527");
  EXPECT_EQ(std::get<std::string>(*lctf->properties().get("open_phase")), "ready");
  EXPECT_EQ(lctf->info().backend, "varispec");
  // The property accepts the device's range, not the config's.
  ASSERT_TRUE(lctf->properties().set("wavelength_nm", 900.0).ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 900.0);
  EXPECT_EQ(lctf->properties().set("wavelength_nm", 600.0).code(), Code::kOutOfRange);
}

TEST_F(VarispecBackend, ColdControllerIsInitialisedAndExercisedAtOpen) {
  sim_config.initialised = false;
  sim_config.exercised = false;
  make();
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_EQ(sim->initialisations(), 1);
  EXPECT_EQ(sim->exercises(), 1);
  EXPECT_GE(clock.elapsed(), 42s);  // I1 30 s + E1 12 s
}

TEST_F(VarispecBackend, SweepTunesEachBandAndWaitsTheSettleTime) {
  config.settle_ms = 80;
  make();
  ASSERT_TRUE(lctf->open().ok());
  for (double nm : {520.0, 540.0, 560.0, 576.0, 600.0}) {
    ASSERT_TRUE(lctf->setWavelength(nm).ok());
    const auto t0 = clock.now();
    ASSERT_TRUE(lctf->waitSettled(1s).ok());
    EXPECT_GE(clock.now() - t0, 50ms);  // the simulated controller is busy 50 ms per tune …
    EXPECT_DOUBLE_EQ(sim->wavelengthNm(), nm);
    EXPECT_DOUBLE_EQ(*lctf->wavelength(), nm);
    EXPECT_FALSE(*lctf->busy());  // … and the 80 ms settle time is over
  }
  const auto log = sim->commandLog();
  EXPECT_NE(std::find(log.begin(), log.end(), "W 576.000"), log.end());
}

TEST_F(VarispecBackend, SettleLongerThanTheTimeoutIsDeadlineExceeded) {
  config.settle_ms = 500;
  make();
  ASSERT_TRUE(lctf->open().ok());
  ASSERT_TRUE(lctf->setWavelength(500).ok());
  EXPECT_EQ(lctf->waitSettled(100ms).code(), Code::kDeadlineExceeded);
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(lctf->waitSettled(1s, stop.get_token()).code(), Code::kAborted);
}

TEST_F(VarispecBackend, OutOfRangeIsRefusedBeforeAnythingIsSent) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  const size_t before = sim->commandLog().size();
  Status st = lctf->setWavelength(900);
  EXPECT_EQ(st.code(), Code::kOutOfRange);
  EXPECT_NE(messageOf(st).find("lctf (varispec)"), std::string::npos);
  EXPECT_EQ(sim->commandLog().size(), before);
}

TEST_F(VarispecBackend, ControllerErrorFailsTheStepNotTheDevice) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->rejectNext(13);
  EXPECT_EQ(lctf->setWavelength(500).code(), Code::kInternal);
  EXPECT_EQ(lctf->state(), DeviceState::Ready);
  EXPECT_TRUE(lctf->setWavelength(500).ok());
}

TEST_F(VarispecBackend, GarbledAnswerIsRecoveredAndCounted) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->faults().garbleNext(2);
  ASSERT_TRUE(lctf->setWavelength(610).ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 610);
  EXPECT_EQ(property("serial_garbled"), 1);
  EXPECT_EQ(property("serial_recoveries"), 1);
}

TEST_F(VarispecBackend, SilentControllerIsDisconnectedAtOnce) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->faults().mute(true);
  Status st = lctf->setWavelength(500);
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
  const auto t0 = clock.now();
  EXPECT_EQ(lctf->setWavelength(510).code(), Code::kUnavailable);
  EXPECT_EQ(lctf->busy().status().code(), Code::kUnavailable);
  EXPECT_EQ(clock.now(), t0);  // no further waiting on a dead line
  sim->faults().mute(false);
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_EQ(property("serial_reconnects"), 1);
  EXPECT_GE(property("serial_timeouts"), 1);
}

TEST_F(VarispecBackend, HangUpMidSweepThenReplug) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  ASSERT_TRUE(lctf->setWavelength(520).ok());
  sim->faults().hangUpAfter(0);
  EXPECT_EQ(lctf->setWavelength(540).code(), Code::kUnavailable);
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
  // Unplugged: the open error names the config key to check.
  plugged = false;
  Status st = lctf->open();
  EXPECT_EQ(st.code(), Code::kNotFound);
  EXPECT_NE(messageOf(st).find("rig.yaml:14: devices.lctf.port"), std::string::npos) << st;
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
  sim->replug(clock.now());
  plugged = true;
  ASSERT_TRUE(lctf->open().ok());
  ASSERT_TRUE(lctf->setWavelength(540).ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 540);
}

TEST_F(VarispecBackend, HardwareSteppedSequenceThroughThePalette) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  ASSERT_TRUE(lctf->armSequence({500, 550, 600}).ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 500);
  EXPECT_TRUE(std::get<bool>(*lctf->properties().get("sequence_armed")));
  sim->syncPulse(clock.now());
  EXPECT_DOUBLE_EQ(*lctf->wavelength(), 550);  // asked of the controller
  EXPECT_EQ(lctf->setWavelength(520).code(), Code::kFailedPrecondition);
  ASSERT_TRUE(lctf->disarmSequence().ok());
  EXPECT_EQ(sim->syncEnabled(), 0);
  EXPECT_DOUBLE_EQ(*lctf->wavelength(), 550);
  EXPECT_EQ(lctf->armSequence({}).code(), Code::kInvalidArgument);
  EXPECT_EQ(lctf->armSequence({500, 900}).code(), Code::kOutOfRange);
}

TEST_F(VarispecBackend, CallsBeforeOpenAreFailedPrecondition) {
  make();
  EXPECT_EQ(lctf->setWavelength(500).code(), Code::kFailedPrecondition);
  EXPECT_EQ(std::get<std::string>(*lctf->properties().get("open_phase")), "closed");
  lctf->close();
  EXPECT_EQ(lctf->state(), DeviceState::Closed);
}

}  // namespace
}  // namespace mvhsi::drivers
