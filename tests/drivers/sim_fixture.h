// SPDX-License-Identifier: Apache-2.0
// A simulated world on a VirtualClock with the synthetic renderer: device timing runs in zero wall time
// and every wait is recorded.
#pragma once

#include <gtest/gtest.h>

#include "core/base/clock.h"
#include "drivers/simulation/scene_renderer.h"
#include "drivers/simulation/synthetic_renderer.h"

namespace mvhsi::drivers::testing {

class SimFixture : public ::testing::Test {
 protected:
  SimFixture() : world_(std::make_unique<simulation::SyntheticRenderer>(), clock_, 7) {}

  double elapsedS() const { return std::chrono::duration<double>(clock_.elapsed()).count(); }

  VirtualClock clock_;
  simulation::SimWorld world_;
};

// A simulated backend with its default config, open on the fixture's world.
template <class Backend, class Config>
class OpenSimDevice : public SimFixture {
 protected:
  void SetUp() override {
    device_ = std::make_unique<Backend>(Config{}, world_, clock_);
    ASSERT_TRUE(device_->open().ok());
  }
  std::unique_ptr<Backend> device_;
};

}  // namespace mvhsi::drivers::testing
