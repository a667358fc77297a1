// SPDX-License-Identifier: Apache-2.0
// Keeps one device connected for the daemon: opens it in the background (a VariSpec initialises for a minute
// and must not hold back the daemon's start), and when the device reports itself gone (Disconnected or
// Error, through its state observer) reopens it with exponential back-off, so a replugged camera comes back
// without a restart. Every change is reported as a DeviceEvent.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <thread>

#include "core/base/clock.h"
#include "drivers/common/device.h"
#include "drivers/rig/device_role.h"

namespace mvhsi::daemon {

// Where the daemon stands with a device.
enum class Connection {
  Connecting,  // being opened for the first time (or after close), in the background
  Connected,   // open
  Lost,        // was connected, is gone: reopened in the background with back-off
  Closed,      // the daemon stopped using it
};
std::string_view toString(Connection connection);

struct ConnectionStatus {
  Connection connection = Connection::Connecting;
  int attempts = 0;        // failed opens since it was last connected
  std::string last_error;  // why the last open failed, or why the device went away
  std::optional<Clock::TimePoint> next_attempt;
};

struct DeviceEvent {
  drivers::DeviceRole role = drivers::DeviceRole::Ccd;
  drivers::DeviceState state = drivers::DeviceState::Closed;  // the device's state after the change
  Connection connection = Connection::Connecting;
  std::string message;  // "ccd (sim): camera vanished during frame 3 …", "reconnected after 2 attempts"
};

struct ReconnectPolicy {
  Clock::Duration first = std::chrono::seconds(1);  // wait before the first retry
  Clock::Duration max = std::chrono::seconds(30);   // the longest wait between retries
};

class DeviceSupervisor {
 public:
  using Report = std::function<void(const DeviceEvent&)>;
  DeviceSupervisor(drivers::DeviceRole role, drivers::Device& device, Clock& clock, ReconnectPolicy policy,
                   Report report);
  ~DeviceSupervisor();  // stop()
  DeviceSupervisor(const DeviceSupervisor&) = delete;
  DeviceSupervisor& operator=(const DeviceSupervisor&) = delete;

  // Opens the device in the background, then watches it.
  void start();
  // Stops watching: an open in progress is cut short (the device's close()), the thread joined.
  void stop();

  ConnectionStatus status() const;
  // What a capture needs: the device open now (reopened at once if it is gone), or Unavailable when it is
  // still initialising in the background after kWaitForOpen.
  Status ensureOpen();
  static constexpr Clock::Duration kWaitForOpen = std::chrono::seconds(5);

 private:
  void run();
  void onStateChange(const drivers::StateChange& change);
  void attempt(std::unique_lock<std::mutex>& lock);
  Clock::Duration backoff(int attempts) const;
  void report(Connection connection, std::string message);

  const drivers::DeviceRole role_;
  drivers::Device& device_;
  Clock& clock_;
  const ReconnectPolicy policy_;
  const Report report_;

  std::mutex report_mutex_;  // from a change of status_ until its event is reported; before mutex_
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  ConnectionStatus status_;
  bool want_open_ = false;  // Connecting or Lost: the thread opens it when next_attempt is due
  bool opening_ = false;    // the thread is inside device_.open()
  bool stopping_ = false;
  std::optional<Clock::TimePoint> opening_since_;
  std::stop_source wake_;  // cuts the back-off sleep short (a new event, stop())
  std::thread thread_;
};

}  // namespace mvhsi::daemon
