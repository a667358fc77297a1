// SPDX-License-Identifier: Apache-2.0
// Downloads and writes a capture's DSLR picture on a thread of its own while the sweep goes on: a picture's
// transfer (over USB, ~1 s for 12 MP) and its TIFF write take about as long as the sweep, so done after it
// they would lengthen every capture. The thread starts once the camera's own transfer is due
// (StillCamera::pictureReadyAt), checked by the capture thread between steps, so download() has nothing
// left to wait for and only the capture thread moves the rig's clock (a virtual clock stays deterministic).
#pragma once

#include <functional>
#include <optional>
#include <thread>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "daemon/sequencer/sequencer.h"

namespace mvhsi::daemon {

// The DSLR picture, downloaded and written.
struct StoredStill {
  cv::Mat rgb;                   // for the frame observer (preview)
  DslrEntry entry;               // the manifest's dslr section
  std::vector<FileEntry> files;  // the picture, and its raw mosaic
};

class StillCollector {
 public:
  using Task = std::function<StatusOr<StoredStill>()>;

  // Starts `task` at once when `ready_at` is nullopt or has passed on `clock`.
  StillCollector(Clock& clock, std::optional<Clock::TimePoint> ready_at, Task task);
  ~StillCollector();  // waits for the task
  StillCollector(const StillCollector&) = delete;
  StillCollector& operator=(const StillCollector&) = delete;

  // Capture thread, between steps: starts the task once its time has come.
  void poll();
  // Capture thread, after the sweep: waits on the clock until the picture is due if the task has not started
  // (a short sweep), then for the task; its result.
  StatusOr<StoredStill> take();

 private:
  void start();

  Clock& clock_;
  const std::optional<Clock::TimePoint> ready_at_;
  Task task_;
  bool started_ = false;
  std::optional<StatusOr<StoredStill>> result_;  // written by the thread, read after join
  std::jthread thread_;
};

}  // namespace mvhsi::daemon
