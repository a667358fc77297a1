// SPDX-License-Identifier: Apache-2.0
// The Kurios backend against its simulator: on the fake port with a VirtualClock (exact timing), and through
// termios on a pseudo-terminal in real time.
#include "drivers/tunable_filter/kurios_tunable_filter.h"

#include <gtest/gtest.h>

#include <thread>

#include "drivers/transport/fake_serial_port.h"
#include "drivers/tunable_filter/kurios_device_sim.h"
#include "tests/drivers/serial_test_support.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using Code = absl::StatusCode;

KuriosConfig baseConfig(const std::string& port) {
  KuriosConfig c;
  c.endpoint.port = port;
  c.endpoint.port_where = "kurios-lctf.yaml:21: devices.lctf.port";
  c.range.fwhm_nm = 20;
  c.settle_ms = 40;
  return c;
}

struct KuriosBackend : ::testing::Test {
  VirtualClock clock;
  KuriosSimConfig sim_config;
  std::unique_ptr<KuriosDeviceSim> sim;
  std::atomic<bool> plugged{true};
  KuriosConfig config = baseConfig("/dev/ttyACM0");
  std::unique_ptr<KuriosTunableFilter> lctf;

  void make(Clock::Duration powered_for = 1h) {
    sim = std::make_unique<KuriosDeviceSim>(sim_config, clock.now());
    clock.advance(powered_for);
    lctf = std::make_unique<KuriosTunableFilter>(
        config, clock, transport::fakeOpener("/dev/ttyACM0", *sim, clock, &plugged));
  }
};

TEST_F(KuriosBackend, OpenIdentifiesSelectsManualModeAndBandwidth) {
  config.bandwidth = KuriosBandwidth::Narrow;
  make();
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_EQ(lctf->range().min_nm, 420);
  EXPECT_EQ(lctf->range().max_nm, 730);
  EXPECT_EQ(lctf->range().fwhm_nm, 20);
  EXPECT_EQ(sim->outputMode(), 1);
  EXPECT_EQ(sim->bandwidth(), 8);
  EXPECT_EQ(std::get<std::string>(*lctf->properties().get("device_serial")), "M00412345");
  EXPECT_DOUBLE_EQ(std::get<double>(*lctf->properties().get("temperature_c")), 37.0);
  EXPECT_EQ(lctf->info().backend, "kurios");
}

TEST_F(KuriosBackend, OpenRightAfterPowerUpWaitsForReady) {
  make(0s);
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_GE(clock.elapsed(), 12s);  // 2 s initialising + 10 s warming up
}

TEST_F(KuriosBackend, SweepWaitsTheConfiguredSettleTime) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  for (double nm : {520.0, 540.0, 560.0, 576.0, 600.0}) {
    ASSERT_TRUE(lctf->setWavelength(nm).ok());
    EXPECT_TRUE(*lctf->busy());
    const auto t0 = clock.now();
    ASSERT_TRUE(lctf->waitSettled(1s).ok());
    EXPECT_LE(clock.now() - t0, 40ms);
    EXPECT_FALSE(*lctf->busy());
    EXPECT_DOUBLE_EQ(sim->wavelengthNm(), nm);
  }
  EXPECT_EQ(lctf->setWavelength(800).code(), Code::kOutOfRange);
}

TEST_F(KuriosBackend, BandwidthPropertyIsSentToTheController) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  ASSERT_TRUE(lctf->properties().setFromString("bandwidth", "medium").ok());
  EXPECT_EQ(sim->bandwidth(), 4);
  EXPECT_EQ(std::get<std::string>(*lctf->properties().get("bandwidth")), "medium");
}

TEST_F(KuriosBackend, TriggeredSequence) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  ASSERT_TRUE(lctf->armSequence({500, 550, 600}).ok());
  EXPECT_EQ(sim->outputMode(), 3);
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 500);
  sim->triggerPulse(clock.now());
  EXPECT_DOUBLE_EQ(*lctf->wavelength(), 550);
  EXPECT_EQ(lctf->setWavelength(520).code(), Code::kFailedPrecondition);
  ASSERT_TRUE(lctf->disarmSequence().ok());
  EXPECT_EQ(sim->outputMode(), 1);
}

TEST_F(KuriosBackend, RefusedCommandFailsTheStepNotTheDevice) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->rejectNext();
  EXPECT_EQ(lctf->setWavelength(500).code(), Code::kInternal);
  EXPECT_EQ(lctf->state(), DeviceState::Ready);
  EXPECT_TRUE(lctf->setWavelength(500).ok());
}

TEST_F(KuriosBackend, SilenceDisconnectsAndHangUpRecoversOnReplug) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->faults().mute(true);
  EXPECT_EQ(lctf->setWavelength(500).code(), Code::kUnavailable);
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
  sim->faults().mute(false);
  Status reopened = lctf->open();
  ASSERT_TRUE(reopened.ok()) << reopened;
  sim->faults().hangUpAfter(0);
  EXPECT_EQ(lctf->setWavelength(510).code(), Code::kUnavailable);
  plugged = false;
  Status st = lctf->open();
  EXPECT_EQ(st.code(), Code::kNotFound);
  EXPECT_NE(messageOf(st).find("kurios-lctf.yaml:21: devices.lctf.port"), std::string::npos) << st;
  sim->replug(clock.now());
  plugged = true;
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_EQ(std::get<int64_t>(*lctf->properties().get("serial_reconnects")), 2);
}

struct KuriosPty : ::testing::Test {
  SteadyClock clock;
  KuriosSimConfig sim_config{.init_time = 100ms, .warmup_time = 150ms};
  std::unique_ptr<KuriosDeviceSim> sim;
  std::unique_ptr<testing::PtyLink> pty;
  std::unique_ptr<KuriosTunableFilter> lctf;

  void make(Clock::Duration powered_for = 1h) {
    sim = std::make_unique<KuriosDeviceSim>(sim_config, clock.now() - powered_for);
    pty = std::make_unique<testing::PtyLink>(*sim, clock, "ttyKURIOS");
    KuriosConfig config = baseConfig(pty->path());
    config.settle_ms = 5;
    config.timing.answer_timeout = 300ms;  // the simulator answers in ~2 ms; this is what silence costs
    config.timing.status_poll = 20ms;
    config.timing.ready_timeout = 5s;
    lctf = std::make_unique<KuriosTunableFilter>(config, clock);
  }
  void TearDown() override {
    lctf.reset();
    pty.reset();
  }
  Status sweep(std::initializer_list<double> bands) {
    for (double nm : bands) {
      MVHSI_RETURN_IF_ERROR(lctf->setWavelength(nm));
      MVHSI_RETURN_IF_ERROR(lctf->waitSettled(2s));
      if (sim->wavelengthNm() != nm) return absl::InternalError("not tuned");
    }
    return OkStatus();
  }
};

TEST_F(KuriosPty, SweepAfterWarmUp) {
  make(0s);
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_TRUE(sweep({520, 540, 560, 576, 600}).ok());
}

TEST_F(KuriosPty, CloseCancelsAnOpenWhileWarmingUp) {
  sim_config.warmup_time = 1h;
  make(0s);
  Status st;
  std::thread opener([&] { st = lctf->open(); });
  while (lctf->openPhase() != transport::OpenPhase::WarmingUp) std::this_thread::sleep_for(1ms);
  lctf->close();
  opener.join();
  EXPECT_EQ(st.code(), Code::kAborted) << st;
  EXPECT_EQ(lctf->state(), DeviceState::Closed);
}

TEST_F(KuriosPty, ErrorRepliesGarbledBytesAndTimeouts) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->rejectNext();
  EXPECT_EQ(lctf->setWavelength(500).code(), Code::kInternal);
  sim->faults().garbleNext(1);  // the prompt: seen as garbled once the answer timeout has passed
  EXPECT_TRUE(sweep({500, 510}).ok());
  sim->faults().mute(true);
  EXPECT_EQ(lctf->setWavelength(520).code(), Code::kUnavailable);
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
}

TEST_F(KuriosPty, HangUpMidSweepThenReopen) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  ASSERT_TRUE(sweep({520}).ok());
  pty->hangUp();
  EXPECT_EQ(sweep({540}).code(), Code::kUnavailable);
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
  pty->replug();
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_TRUE(sweep({540, 560}).ok());
}

}  // namespace
}  // namespace mvhsi::drivers
