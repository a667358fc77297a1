// SPDX-License-Identifier: Apache-2.0
#include "daemon/devices/device_supervisor.h"

#include <fmt/format.h>

#include <algorithm>

namespace mvhsi::daemon {

using drivers::DeviceState;

std::string_view toString(Connection connection) {
  switch (connection) {
    case Connection::Connecting:
      return "connecting";
    case Connection::Connected:
      return "connected";
    case Connection::Lost:
      return "lost";
    case Connection::Closed:
      return "closed";
  }
  return "?";
}

DeviceSupervisor::DeviceSupervisor(drivers::DeviceRole role, drivers::Device& device, Clock& clock,
                                   ReconnectPolicy policy, Report report)
    : role_(role), device_(device), clock_(clock), policy_(policy), report_(std::move(report)) {
  device_.setStateObserver(
      [this](const drivers::DeviceInfo&, const drivers::StateChange& change) { onStateChange(change); });
}

DeviceSupervisor::~DeviceSupervisor() {
  stop();
  device_.setStateObserver({});
}

void DeviceSupervisor::start() {
  std::lock_guard lock(mutex_);
  if (thread_.joinable()) return;
  const bool open = device_.state() == DeviceState::Ready || device_.state() == DeviceState::Busy;
  status_.connection = open ? Connection::Connected : Connection::Connecting;
  want_open_ = !open;
  status_.next_attempt = clock_.now();
  thread_ = std::thread([this] { run(); });
}

void DeviceSupervisor::stop() {
  {
    std::lock_guard lock(mutex_);
    if (!thread_.joinable()) return;
    stopping_ = true;
    wake_.request_stop();
  }
  cv_.notify_all();
  device_.close();  // cuts an open in progress short
  thread_.join();
  std::lock_guard lock(mutex_);
  status_.connection = Connection::Closed;
}

ConnectionStatus DeviceSupervisor::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

Clock::Duration DeviceSupervisor::backoff(int attempts) const {
  Clock::Duration d = policy_.first;
  for (int i = 1; i < attempts && d < policy_.max; ++i) d *= 2;
  return std::min(d, policy_.max);
}

void DeviceSupervisor::report(Connection connection, std::string message) {
  if (report_) report_(DeviceEvent{role_, device_.state(), connection, std::move(message)});
}

// The device's own view: gone (Disconnected, Error) starts the reconnection, Ready ends it, whoever opened
// it. report_mutex_ spans the change and its event, so listeners see the changes in the order they happened
// (the reopen of a lost device may finish on the supervisor's thread before "lost" is reported).
void DeviceSupervisor::onStateChange(const drivers::StateChange& change) {
  std::lock_guard in_order(report_mutex_);
  Connection now;
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    if (change.to == DeviceState::Disconnected || change.to == DeviceState::Error) {
      if (status_.connection == Connection::Connected) {
        status_.connection = Connection::Lost;
        status_.attempts = 0;
        status_.last_error = change.reason;
        status_.next_attempt = clock_.now() + policy_.first;
        want_open_ = true;
        wake_.request_stop();
      }
    } else if (change.to == DeviceState::Ready && status_.connection != Connection::Connected) {
      status_.connection = Connection::Connected;
      status_.attempts = 0;
      status_.next_attempt.reset();
      want_open_ = false;
    } else {
      return;  // Busy ⇄ Ready, or a close: nothing changes for the connection
    }
    now = status_.connection;
  }
  cv_.notify_all();
  report(now, change.reason.empty() ? std::string(drivers::toString(change.to)) : change.reason);
}

void DeviceSupervisor::run() {
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    if (!want_open_) {
      cv_.wait(lock, [&] { return stopping_ || want_open_; });
      continue;
    }
    if (status_.next_attempt && clock_.now() < *status_.next_attempt) {
      wake_ = std::stop_source();
      const std::stop_token token = wake_.get_token();
      const Clock::TimePoint deadline = *status_.next_attempt;
      lock.unlock();
      clock_.sleepUntil(deadline, token);
      lock.lock();
      continue;
    }
    attempt(lock);
  }
}

// One open(), without the lock (it may take long); failures schedule the next one.
void DeviceSupervisor::attempt(std::unique_lock<std::mutex>& lock) {
  opening_ = true;
  opening_since_ = clock_.now();
  lock.unlock();
  const Status st = device_.open();
  std::unique_lock in_order(report_mutex_);  // taken before mutex_, as onStateChange does
  lock.lock();
  opening_ = false;
  opening_since_.reset();
  if (st.ok() || stopping_) return;  // the observer saw Ready
  ++status_.attempts;
  status_.last_error = messageOf(st);
  const Clock::Duration wait = backoff(status_.attempts);
  status_.next_attempt = clock_.now() + wait;
  const Connection connection = status_.connection;
  const std::string message = fmt::format("{}; retrying in {:.0f} s (attempt {})", status_.last_error,
                                          std::chrono::duration<double>(wait).count(), status_.attempts + 1);
  lock.unlock();
  report(connection, message);
  in_order.unlock();
  lock.lock();
}

Status DeviceSupervisor::ensureOpen() {
  if (device_.state() == DeviceState::Ready || device_.state() == DeviceState::Busy) return OkStatus();
  // A background open that is about to finish is waited for; a long initialisation is not.
  const Clock::TimePoint give_up = clock_.now() + kWaitForOpen;
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (!opening_) break;
      if (clock_.now() >= give_up)
        return absl::UnavailableError(fmt::format(
            "{} is still initialising ({:.0f} s so far); start the capture when `mvhsictl devices` shows it "
            "connected",
            drivers::toString(role_), std::chrono::duration<double>(clock_.now() - *opening_since_).count()));
    }
    clock_.sleepFor(std::chrono::milliseconds(10));
  }
  return device_.open();
}

}  // namespace mvhsi::daemon
