// SPDX-License-Identifier: Apache-2.0
// The state of one Sequencer::run (shared by sequencer.cpp and capture_steps.cpp).
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include "daemon/sequencer/sequencer.h"

namespace mvhsi::daemon {

// The DSLR picture, downloaded and written once the sweep is done.
struct StoredStill {
  cv::Mat rgb;                   // for the frame observer (preview)
  DslrEntry entry;               // the manifest's dslr section
  std::vector<FileEntry> files;  // the picture, and its raw mosaic
};

struct Sequencer::Run {
  const CapturePlan& plan;
  CaptureControl& control;
  const ProgressCallback& progress;
  Manifest manifest{};
  drivers::Target target = drivers::Target::Scene;
  bool lights_off = false;
  std::vector<std::pair<drivers::LightSource*, bool>> lights_before{};  // output state to restore
  int step_index = 0;
  std::optional<double> commanded_nm{};  // where the light path was last sent (it may still be settling)
  bool frame_attempt = false;            // the running attempt got as far as the camera
  bool lens_capped = false;              // the operator capped the lens for the darks
  bool stopped = false;                  // abort or stop-after-step ended the run: the capture is "aborted"
  // The DSLR step whose picture waits in the camera (it transfers on its own during the sweep).
  std::optional<size_t> still_step{};
};

}  // namespace mvhsi::daemon
