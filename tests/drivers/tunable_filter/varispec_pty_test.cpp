// SPDX-License-Identifier: Apache-2.0
// The VariSpec backend through the real termios path: its simulator on a pseudo-terminal, in real time
// (the simulated controller is made quick: a 150 ms I1, a 10 ms tune).
#include <gtest/gtest.h>

#include <thread>

#include "drivers/tunable_filter/varispec_device_sim.h"
#include "drivers/tunable_filter/varispec_tunable_filter.h"
#include "tests/drivers/serial_test_support.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using Code = absl::StatusCode;

struct VarispecPty : ::testing::Test {
  SteadyClock clock;
  VarispecSimConfig sim_config{.init_time = 150ms, .exercise_time = 100ms, .tune_time = 10ms};
  std::unique_ptr<VarispecDeviceSim> sim;
  std::unique_ptr<testing::PtyLink> pty;
  VarispecConfig config;
  std::unique_ptr<VarispecTunableFilter> lctf;

  void make() {
    sim = std::make_unique<VarispecDeviceSim>(sim_config);
    pty = std::make_unique<testing::PtyLink>(*sim, clock, "ttyVARISPEC");
    config.endpoint.port = pty->path();
    config.endpoint.port_where = "varispec-lctf.yaml:20: devices.lctf.port";
    config.settle_ms = 5;
    config.timing.answer_timeout = 300ms;  // the simulator answers in ~2 ms; this is what silence costs
    config.timing.init_poll = 20ms;
    config.timing.init_timeout = 5s;
    lctf = std::make_unique<VarispecTunableFilter>(config, clock);
  }
  void TearDown() override {
    lctf.reset();
    pty.reset();
  }
  Status sweep(std::initializer_list<double> bands) {
    for (double nm : bands) {
      MVHSI_RETURN_IF_ERROR(lctf->setWavelength(nm));
      MVHSI_RETURN_IF_ERROR(lctf->waitSettled(2s));
      if (sim->wavelengthNm() != nm)
        return absl::InternalError(fmt::format("filter at {}", sim->wavelengthNm()));
    }
    return OkStatus();
  }
};

TEST_F(VarispecPty, NormalSweep) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_TRUE(sweep({520, 540, 560, 576, 600}).ok());
  EXPECT_EQ(lctf->state(), DeviceState::Ready);
}

TEST_F(VarispecPty, SlowInitialisationAtOpen) {
  sim_config.initialised = false;
  sim_config.exercised = false;
  make();
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_EQ(sim->initialisations(), 1);
  EXPECT_EQ(sim->exercises(), 1);
  EXPECT_TRUE(sweep({550}).ok());
}

TEST_F(VarispecPty, CloseCancelsAnOpenDuringInitialisation) {
  sim_config.initialised = false;
  sim_config.init_time = 1h;
  make();
  Status st;
  std::thread opener([&] { st = lctf->open(); });
  while (lctf->openPhase() != transport::OpenPhase::Initialising) std::this_thread::sleep_for(1ms);
  lctf->close();  // cancels the open in progress
  opener.join();
  EXPECT_EQ(st.code(), Code::kAborted) << st;  // not the 5 s init_timeout
  EXPECT_EQ(lctf->state(), DeviceState::Closed);
}

TEST_F(VarispecPty, BusyControllerIsWaitedFor) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->busyUntil(clock.now() + 200ms);
  ASSERT_TRUE(lctf->setWavelength(610).ok());  // queued behind the busy period
  EXPECT_TRUE(*lctf->busy());
  ASSERT_TRUE(lctf->waitSettled(2s).ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 610);
}

TEST_F(VarispecPty, ErrorReplies) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->rejectNext(12);
  EXPECT_EQ(lctf->setWavelength(500).code(), Code::kOutOfRange);
  EXPECT_TRUE(sweep({500}).ok());
}

TEST_F(VarispecPty, GarbledBytes) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->faults().garbleNext(3);
  EXPECT_TRUE(sweep({530, 560}).ok());
  EXPECT_GE(std::get<int64_t>(*lctf->properties().get("serial_garbled")), 1);
}

TEST_F(VarispecPty, TimeoutMakesItDisconnected) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->faults().mute(true);
  EXPECT_EQ(lctf->setWavelength(500).code(), Code::kUnavailable);
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
  sim->faults().mute(false);
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_TRUE(sweep({500}).ok());
}

TEST_F(VarispecPty, HangUpMidSweepThenReopen) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  ASSERT_TRUE(sweep({520, 540}).ok());
  pty->hangUp();
  Status st = sweep({560});
  EXPECT_EQ(st.code(), Code::kUnavailable) << st;
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
  EXPECT_EQ(lctf->setWavelength(576).code(), Code::kUnavailable);
  // Still unplugged: the error names the config key.
  st = lctf->open();
  EXPECT_EQ(st.code(), Code::kNotFound) << st;
  EXPECT_NE(messageOf(st).find("devices.lctf.port"), std::string::npos);
  pty->replug();
  ASSERT_TRUE(lctf->open().ok());
  EXPECT_TRUE(sweep({560, 576, 600}).ok());
}

TEST_F(VarispecPty, SimulatorHangsUpAfterCommands) {
  make();
  ASSERT_TRUE(lctf->open().ok());
  sim->faults().hangUpAfter(3);
  EXPECT_EQ(sweep({520, 540, 560, 576}).code(), Code::kUnavailable);
  EXPECT_EQ(lctf->state(), DeviceState::Disconnected);
  lctf->close();  // bounded on a dead line
  EXPECT_EQ(lctf->state(), DeviceState::Closed);
}

}  // namespace
}  // namespace mvhsi::drivers
