// SPDX-License-Identifier: Apache-2.0
// The Cornerstone backend against its simulator: on the fake port with a VirtualClock (exact move timing),
// and through termios on a pseudo-terminal in real time.
#include "drivers/light_source/cornerstone_light_source.h"

#include <gtest/gtest.h>

#include "drivers/light_source/cornerstone_device_sim.h"
#include "drivers/transport/fake_serial_port.h"
#include "tests/drivers/serial_test_support.h"

namespace mvhsi::drivers {
namespace {

using namespace std::chrono_literals;
using Code = absl::StatusCode;

CornerstoneConfig baseConfig(const std::string& port) {
  CornerstoneConfig c;
  c.endpoint.port = port;
  c.endpoint.port_where = "cornerstone-source.yaml:23: devices.ol490.port";
  c.range.resolution_nm = 10;
  c.shutter_ms = 50;
  return c;
}

double peakOf(const Spectrum& s) {
  double best = 0, at = 0;
  for (size_t i = 0; i < s.values.size(); ++i)
    if (s.values[i] > best) best = s.values[i], at = s.start_nm + double(i) * s.step_nm;
  return at;
}

struct CornerstoneBackend : ::testing::Test {
  VirtualClock clock;
  CornerstoneSimConfig sim_config;
  std::unique_ptr<CornerstoneDeviceSim> sim;
  std::atomic<bool> plugged{true};
  CornerstoneConfig config = baseConfig("/dev/ttyS0");
  std::unique_ptr<CornerstoneLightSource> mono;

  void make() {
    sim = std::make_unique<CornerstoneDeviceSim>(sim_config);
    mono = std::make_unique<CornerstoneLightSource>(
        config, clock, transport::fakeOpener("/dev/ttyS0", *sim, clock, &plugged));
  }
};

TEST_F(CornerstoneBackend, OpenSetsHandshakeAndClosesTheShutter) {
  make();
  ASSERT_TRUE(mono->open().ok());
  EXPECT_TRUE(sim->handshake());
  EXPECT_FALSE(sim->shutterOpen());
  EXPECT_FALSE(*mono->outputOn());
  EXPECT_EQ(std::get<std::string>(*mono->properties().get("identity")), "Cornerstone 260 (simulated) v1.0");
  EXPECT_DOUBLE_EQ(std::get<double>(*mono->properties().get("centre_nm")), 500.0);
  EXPECT_EQ(mono->info().backend, "cornerstone");
  EXPECT_TRUE(mono->range().tunable);
}

TEST_F(CornerstoneBackend, SweepMovesTheGratingAndTheMoveOverlapsTheCaller) {
  make();
  ASSERT_TRUE(mono->open().ok());
  ASSERT_TRUE(mono->setOutput(true).ok());
  for (double nm : {520.0, 540.0, 560.0, 576.0, 600.0}) {
    const auto t0 = clock.now();
    ASSERT_TRUE(mono->setBand(nm, 10).ok());
    EXPECT_LT(clock.now() - t0, 10ms);  // accepted: the grating is still on its way
    EXPECT_TRUE(std::get<bool>(*mono->properties().get("moving")));
    ASSERT_TRUE(mono->waitSettled(5s).ok());
    EXPECT_GE(clock.now() - t0, 150ms);  // the simulated move: 150 ms + 1 ms/nm
    EXPECT_DOUBLE_EQ(sim->wavelengthNm(), nm);
    EXPECT_NEAR(peakOf(mono->emittedSpectrum()), nm, 0.5);
  }
  ASSERT_TRUE(mono->setOutput(false).ok());
  EXPECT_EQ(peakOf(mono->emittedSpectrum()), 0.0);  // all zero when the shutter is closed
}

TEST_F(CornerstoneBackend, RefusesWhatAMonochromatorCannotDo) {
  make();
  ASSERT_TRUE(mono->open().ok());
  EXPECT_EQ(mono->setBand(550, 2).code(), Code::kInvalidArgument);  // the slits give 10 nm
  EXPECT_EQ(mono->setBand(550, 10, 0.5).code(), Code::kInvalidArgument);
  EXPECT_EQ(mono->setBand(900, 10).code(), Code::kOutOfRange);
  Spectrum white{.start_nm = 380, .step_nm = 4, .values = std::vector<double>(101, 1.0)};
  Status st = mono->setSpectrum(white);
  EXPECT_EQ(st.code(), Code::kFailedPrecondition);
  EXPECT_NE(messageOf(st).find("zero_order_white"), std::string::npos);
}

TEST_F(CornerstoneBackend, WhiteLightInZeroOrderWhenEnabled) {
  config.zero_order_white = true;
  make();
  ASSERT_TRUE(mono->open().ok());
  Spectrum white{.start_nm = 380, .step_nm = 4, .values = std::vector<double>(101, 1.0)};
  ASSERT_TRUE(mono->setSpectrum(white).ok());
  ASSERT_TRUE(mono->setOutput(true).ok());
  ASSERT_TRUE(mono->waitSettled(5s).ok());
  EXPECT_DOUBLE_EQ(sim->wavelengthNm(), 0.0);
  EXPECT_TRUE(std::get<bool>(*mono->properties().get("zero_order")));
}

TEST_F(CornerstoneBackend, ShortTimeoutLeavesTheMovePendingAndMoveTimeoutNeedsAReopen) {
  sim_config.move_ms_per_nm = 100;  // 10 s per 100 nm
  config.timing.move_timeout = 5s;
  make();
  ASSERT_TRUE(mono->open().ok());
  ASSERT_TRUE(mono->setBand(530, 10).ok());  // 3 s
  EXPECT_EQ(mono->waitSettled(1s).code(), Code::kDeadlineExceeded);
  ASSERT_TRUE(mono->waitSettled(5s).ok());
  ASSERT_TRUE(mono->setBand(700, 10).ok());  // 17 s: beyond move_timeout_s
  Status st = mono->waitSettled(60s);
  EXPECT_EQ(st.code(), Code::kDeadlineExceeded) << st;
  EXPECT_NE(messageOf(st).find("move_timeout_s"), std::string::npos);
  EXPECT_EQ(mono->state(), DeviceState::Error);
  clock.advance(20s);
  ASSERT_TRUE(mono->open().ok());
  EXPECT_DOUBLE_EQ(std::get<double>(*mono->properties().get("centre_nm")), 700.0);
}

TEST_F(CornerstoneBackend, DestinationTheGratingRefusesIsOutOfRange) {
  sim_config.max_nm = 700;  // the installed grating stops short of the configured range
  make();
  ASSERT_TRUE(mono->open().ok());
  ASSERT_TRUE(mono->setBand(750, 10).ok());
  Status st = mono->waitSettled(5s);
  EXPECT_EQ(st.code(), Code::kOutOfRange) << st;
  EXPECT_EQ(mono->state(), DeviceState::Ready);
  EXPECT_DOUBLE_EQ(std::get<double>(*mono->properties().get("centre_nm")), 500.0);  // it stayed
}

TEST_F(CornerstoneBackend, GratingChosenAtOpen) {
  config.grating = 2;
  make();
  ASSERT_TRUE(mono->open().ok());
  EXPECT_EQ(sim->grating(), 2);
  EXPECT_GE(clock.elapsed(), 10s);
}

TEST_F(CornerstoneBackend, CloseShutsTheShutter) {
  make();
  ASSERT_TRUE(mono->open().ok());
  ASSERT_TRUE(mono->setOutput(true).ok());
  EXPECT_TRUE(sim->shutterOpen());
  mono->close();
  EXPECT_FALSE(sim->shutterOpen());
  EXPECT_EQ(mono->state(), DeviceState::Closed);
}

TEST_F(CornerstoneBackend, HangUpMidMoveThenReplug) {
  make();
  ASSERT_TRUE(mono->open().ok());
  ASSERT_TRUE(mono->setBand(600, 10).ok());
  sim->faults().hangUpNow();
  EXPECT_EQ(mono->waitSettled(5s).code(), Code::kUnavailable);
  EXPECT_EQ(mono->state(), DeviceState::Disconnected);
  EXPECT_EQ(mono->setOutput(true).code(), Code::kUnavailable);
  plugged = false;
  Status st = mono->open();
  EXPECT_NE(messageOf(st).find("devices.ol490.port"), std::string::npos) << st;
  sim->replug(clock.now());
  plugged = true;
  st = mono->open();
  ASSERT_TRUE(st.ok()) << st;
  ASSERT_TRUE(mono->setBand(610, 10).ok());
  ASSERT_TRUE(mono->waitSettled(5s).ok());
}

struct CornerstonePty : ::testing::TestWithParam<bool> {
  SteadyClock clock;
  CornerstoneSimConfig sim_config{.move_base = 20ms, .move_ms_per_nm = 0.2};
  std::unique_ptr<CornerstoneDeviceSim> sim;
  std::unique_ptr<testing::PtyLink> pty;
  std::unique_ptr<CornerstoneLightSource> mono;

  void SetUp() override {
    sim = std::make_unique<CornerstoneDeviceSim>(sim_config);
    pty = std::make_unique<testing::PtyLink>(*sim, clock, "ttyCORNERSTONE");
    CornerstoneConfig config = baseConfig(pty->path());
    config.crlf = GetParam();
    config.shutter_ms = 5;
    config.timing.answer_timeout = 300ms;
    config.timing.move_timeout = 3s;
    mono = std::make_unique<CornerstoneLightSource>(config, clock);
  }
  void TearDown() override {
    mono.reset();
    pty.reset();
  }
  Status sweep(std::initializer_list<double> bands) {
    for (double nm : bands) {
      MVHSI_RETURN_IF_ERROR(mono->setBand(nm, 10));
      MVHSI_RETURN_IF_ERROR(mono->waitSettled(3s));
      if (sim->wavelengthNm() != nm) return absl::InternalError("not there");
    }
    return OkStatus();
  }
};

TEST_P(CornerstonePty, SweepWithErrorsGarbledBytesAndTimeouts) {
  ASSERT_TRUE(mono->open().ok());
  ASSERT_TRUE(mono->setOutput(true).ok());
  EXPECT_TRUE(sweep({520, 540, 560}).ok());
  sim->rejectNext(2);
  EXPECT_EQ(mono->setOutput(false).code(), Code::kInvalidArgument);
  sim->faults().garbleNext(2);
  EXPECT_TRUE(sweep({576, 600}).ok());
  sim->faults().mute(true);
  EXPECT_EQ(mono->setOutput(false).code(), Code::kUnavailable);
  EXPECT_EQ(mono->state(), DeviceState::Disconnected);
}

TEST_P(CornerstonePty, HangUpMidMoveThenReopen) {
  ASSERT_TRUE(mono->open().ok());
  ASSERT_TRUE(sweep({520}).ok());
  ASSERT_TRUE(mono->setBand(700, 10).ok());
  pty->hangUp();
  EXPECT_EQ(mono->waitSettled(3s).code(), Code::kUnavailable);
  EXPECT_EQ(mono->state(), DeviceState::Disconnected);
  pty->replug();
  ASSERT_TRUE(mono->open().ok());
  EXPECT_TRUE(sweep({540, 560}).ok());
}

INSTANTIATE_TEST_SUITE_P(Terminators, CornerstonePty, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "CrLf" : "Lf"; });

}  // namespace
}  // namespace mvhsi::drivers
