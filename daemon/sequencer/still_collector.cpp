// SPDX-License-Identifier: Apache-2.0
#include "daemon/sequencer/still_collector.h"

#include <fmt/format.h>

#include <exception>

namespace mvhsi::daemon {

StillCollector::StillCollector(Clock& clock, std::optional<Clock::TimePoint> ready_at, Task task)
    : clock_(clock), ready_at_(ready_at), task_(std::move(task)) {
  poll();
}

StillCollector::~StillCollector() {
  if (thread_.joinable()) thread_.join();
}

void StillCollector::poll() {
  if (!started_ && (!ready_at_ || clock_.now() >= *ready_at_)) start();
}

void StillCollector::start() {
  started_ = true;
  thread_ = std::jthread([this] {
    try {
      result_ = task_();
    } catch (const std::exception& e) {  // an encoder or a driver that throws must not end the daemon
      result_ = absl::InternalError(fmt::format("downloading the DSLR picture: {}", e.what()));
    }
  });
}

StatusOr<StoredStill> StillCollector::take() {
  if (!started_) {
    if (ready_at_) clock_.sleepUntil(*ready_at_);  // the transfer cannot be cut short
    start();
  }
  if (thread_.joinable()) thread_.join();
  if (!result_) return absl::InternalError("the DSLR picture was taken already");
  StatusOr<StoredStill> out = std::move(*result_);
  result_.reset();
  return out;
}

}  // namespace mvhsi::daemon
