// SPDX-License-Identifier: Apache-2.0
// WatchDevices: the daemon channel's device events (the recent ones first), until the client cancels.
#pragma once

#include <grpcpp/grpcpp.h>

#include <deque>
#include <mutex>

#include "daemon/controller/event_hub.h"
#include "daemon/server/conversions.h"

namespace mvhsi::daemon {

// Events arrive from the EventHub under its lock: they are only queued. The stream subscribes in start()
// (not the constructor, so a replayed event never meets a half-built object) and deletes itself in OnDone.
class DeviceEventStream final : public grpc::ServerWriteReactor<pb::DeviceEvent> {
 public:
  explicit DeviceEventStream(EventHub& hub) : hub_(hub) {}
  void start();

  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  void onEvent(const DaemonEvent& e);
  void pump();  // mutex_ held

  EventHub& hub_;
  std::mutex mutex_;
  uint64_t token_ = 0;
  std::deque<pb::DeviceEvent> queue_;
  pb::DeviceEvent current_;
  bool writing_ = false, finished_ = false;
};

}  // namespace mvhsi::daemon
