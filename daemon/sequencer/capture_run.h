// SPDX-License-Identifier: Apache-2.0
// The state of one Sequencer::run (shared by sequencer.cpp and capture_steps.cpp).
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <utility>
#include <vector>

#include "daemon/sequencer/frame_writer.h"
#include "daemon/sequencer/sequencer.h"
#include "daemon/sequencer/still_collector.h"

namespace mvhsi::daemon {

// What the manifest says of a CCD frame once it is on disk (the camera's settings as they were when it was
// taken: the next step may change them before the write ends).
struct FrameRecord {
  drivers::Frame frame;  // without pixels
  double gain = 1;
  int binning = 1;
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
  // The DSLR step whose picture waits in the camera (it transfers on its own during the sweep), and what
  // downloads and writes it beside the sweep.
  std::optional<size_t> still_step{};
  std::unique_ptr<StillCollector> still{};
  // Writes the CCD frames; their steps finish on its thread, in order, as their files land (frameWritten).
  std::unique_ptr<FrameWriter> writer{};
  std::mutex emit_mutex{};  // progress events come from the capture thread and the writer's
};

}  // namespace mvhsi::daemon
