// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "drivers/common/white_target.h"
#include "drivers/simulation/scene_renderer.h"

namespace mvhsi::drivers::simulation {

// The simulated rig's white tile: the SimWorld renders the tile or the scene at once.
class SimWhiteTarget final : public WhiteTarget {
 public:
  explicit SimWhiteTarget(SimWorld& world) : world_(world) {}
  Status place(Target target, std::stop_token) override {
    world_.setTarget(target);
    return OkStatus();
  }

 private:
  SimWorld& world_;
};

}  // namespace mvhsi::drivers::simulation
