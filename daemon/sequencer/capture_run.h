// SPDX-License-Identifier: Apache-2.0
// The state of one Sequencer::run (shared by sequencer.cpp and capture_steps.cpp).
#pragma once

#include <utility>
#include <vector>

#include "daemon/sequencer/sequencer.h"

namespace mvhsi::daemon {

struct Sequencer::Run {
  const CapturePlan& plan;
  CaptureControl& control;
  const ProgressCallback& progress;
  Manifest manifest{};
  drivers::Target target = drivers::Target::Scene;
  bool lights_off = false;
  std::vector<std::pair<drivers::LightSource*, bool>> lights_before{};  // output state to restore
  int step_index = 0;
  bool stopped = false;  // abort or stop-after-step ended the run: the capture is "aborted"
};

}  // namespace mvhsi::daemon
