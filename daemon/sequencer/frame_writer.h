// SPDX-License-Identifier: Apache-2.0
// Writes a capture's CCD frames (TIFF encoding, checksum, fsync) on a thread of its own, in the order they
// were taken, so that the disk overlaps the next band's exposure instead of sitting between exposures. Each
// frame's `done` runs on that thread once its file is on disk (the sequencer enters it in the manifest and
// finishes its step there), before the next frame is written. At most `max_waiting` frames wait (memory
// stays bounded; submit() blocks beyond that). After a failure nothing more is written: `done` of the frames
// still waiting gets Aborted, and status() and drain() return the first failure.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <thread>

#include "core/io/tiff.h"
#include "daemon/storage/capture_store.h"

namespace mvhsi::daemon {

class FrameWriter {
 public:
  struct Frame {
    std::string file, role;
    cv::Mat pixels;
    io::TiffTags tags;
    std::function<Status(StatusOr<FileEntry>)> done;
  };

  FrameWriter(CaptureStore& store, std::string capture_id, size_t max_waiting = 3);
  ~FrameWriter();  // drains
  FrameWriter(const FrameWriter&) = delete;
  FrameWriter& operator=(const FrameWriter&) = delete;

  void submit(Frame frame);
  // The first failure so far (OK while every frame was written and done).
  Status status();
  // Waits until every submitted frame is written and done; the first failure.
  Status drain();

 private:
  void loop(std::stop_token stop);

  CaptureStore& store_;
  const std::string id_;
  const size_t max_waiting_;
  std::mutex mutex_;
  std::condition_variable_any changed_;
  std::deque<Frame> queue_;
  bool busy_ = false;
  Status failure_;
  std::jthread thread_;  // last: started once the rest is built
};

}  // namespace mvhsi::daemon
