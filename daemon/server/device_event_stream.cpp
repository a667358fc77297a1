// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/device_event_stream.h"

namespace mvhsi::daemon {

void DeviceEventStream::start() {
  attach(hub_.subscribe(EventHub::kDaemonChannel, [this](const DaemonEvent& e) { onEvent(e); }));
}

void DeviceEventStream::onEvent(const DaemonEvent& e) {
  if (e.type != DaemonEvent::Type::DeviceChanged) return;
  std::lock_guard lock(mutex_);
  if (!accepting()) return;
  push(toDeviceEvent(e));
}

}  // namespace mvhsi::daemon
