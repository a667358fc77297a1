// SPDX-License-Identifier: Apache-2.0
// WatchDevices: the daemon channel's device events (the recent ones first), until the client cancels.
#pragma once

#include "daemon/controller/event_hub.h"
#include "daemon/server/conversions.h"
#include "daemon/server/queued_stream.h"

namespace mvhsi::daemon {

// Subscribes in start() (not the constructor, so a replayed event never meets a half-built object).
class DeviceEventStream final : public QueuedStream<pb::DeviceEvent> {
 public:
  explicit DeviceEventStream(EventHub& hub) : hub_(hub) {}
  void start();

 private:
  void onEvent(const DaemonEvent& e);
  void unsubscribe(uint64_t token) override { hub_.unsubscribe(token); }

  EventHub& hub_;
};

}  // namespace mvhsi::daemon
