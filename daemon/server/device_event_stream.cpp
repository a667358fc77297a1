// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/device_event_stream.h"

namespace mvhsi::daemon {

void DeviceEventStream::start() {
  const uint64_t token =
      hub_.subscribe(EventHub::kDaemonChannel, [this](const DaemonEvent& e) { onEvent(e); });
  std::lock_guard lock(mutex_);
  token_ = token;
}

void DeviceEventStream::onEvent(const DaemonEvent& e) {
  if (e.type != DaemonEvent::Type::DeviceChanged) return;
  std::lock_guard lock(mutex_);
  if (finished_) return;
  queue_.push_back(toDeviceEvent(e));
  pump();
}

void DeviceEventStream::pump() {
  if (writing_ || finished_ || queue_.empty()) return;
  current_ = std::move(queue_.front());
  queue_.pop_front();
  writing_ = true;
  StartWrite(&current_);
}

void DeviceEventStream::OnWriteDone(bool ok) {
  std::lock_guard lock(mutex_);
  writing_ = false;
  if (!ok) {
    if (!finished_) {
      finished_ = true;
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
    }
    return;
  }
  pump();
}

void DeviceEventStream::OnCancel() {
  std::lock_guard lock(mutex_);
  if (!finished_) {
    finished_ = true;
    Finish(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
  }
}

void DeviceEventStream::OnDone() {
  uint64_t token;
  {
    std::lock_guard lock(mutex_);
    token = token_;
  }
  if (token) hub_.unsubscribe(token);  // waits for a callback in progress to return
  delete this;
}

}  // namespace mvhsi::daemon
