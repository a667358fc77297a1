// SPDX-License-Identifier: Apache-2.0
#include "daemon/sequencer/frame_writer.h"

#include <fmt/format.h>

namespace mvhsi::daemon {

FrameWriter::FrameWriter(CaptureStore& store, std::string capture_id, size_t max_waiting)
    : store_(store),
      id_(std::move(capture_id)),
      max_waiting_(std::max<size_t>(1, max_waiting)),
      thread_([this](std::stop_token st) { loop(st); }) {}

FrameWriter::~FrameWriter() {
  (void)drain();
  thread_.request_stop();
  changed_.notify_all();
}

void FrameWriter::submit(Frame frame) {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return queue_.size() < max_waiting_; });
  queue_.push_back(std::move(frame));
  changed_.notify_all();
}

Status FrameWriter::status() {
  std::lock_guard lock(mutex_);
  return failure_;
}

Status FrameWriter::drain() {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return queue_.empty() && !busy_; });
  return failure_;
}

void FrameWriter::loop(std::stop_token stop) {
  std::unique_lock lock(mutex_);
  for (;;) {
    changed_.wait(lock, stop, [&] { return !queue_.empty(); });
    if (queue_.empty()) return;  // stop requested, nothing left
    Frame f = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    const bool failed = !failure_.ok();
    changed_.notify_all();  // a place in the queue is free
    lock.unlock();
    StatusOr<FileEntry> entry =
        failed ? StatusOr<FileEntry>(absl::AbortedError(fmt::format(
                     "capture {}: {} not written: an earlier frame could not be written", id_, f.file)))
               : store_.writeTiff(id_, f.file, f.pixels, f.role, f.tags);
    const Status done = f.done ? f.done(std::move(entry)) : entry.status();
    lock.lock();
    if (failure_.ok()) failure_ = done;
    busy_ = false;
    changed_.notify_all();
  }
}

}  // namespace mvhsi::daemon
