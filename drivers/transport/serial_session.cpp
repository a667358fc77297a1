// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/serial_session.h"

namespace mvhsi::drivers::transport {

using Code = absl::StatusCode;

SerialSession::SerialSession(Clock& clock, SerialEndpoint endpoint, SerialPortOpener opener, DeviceCore& core)
    : endpoint_(std::move(endpoint)), opener_(std::move(opener)), core_(core), link_(clock) {}

void SerialSession::cancelOpen() {
  std::lock_guard lock(stop_mutex_);
  open_stop_.request_stop();
}

Status SerialSession::check(Status st) {
  status_.publish(link_.stats());
  if (st.code() == Code::kUnavailable) {
    link_.detach();
    core_.setState(DeviceState::Disconnected);
  }
  return st;
}

Status SerialSession::withEndpoint(Status st) const {
  if (st.code() != Code::kUnavailable || endpoint_.port_where.empty()) return st;
  // A device that does not answer: say which config key names the port, so the user knows where to look.
  std::string message = messageOf(st);
  const std::string prefix = core_.who() + ": ";
  if (message.rfind(prefix, 0) == 0) message.erase(0, prefix.size());
  return Status(st.code(),
                fmt::format("{}{} ({}): {}", prefix, endpoint_.port_where, endpoint_.port, message));
}

Status SerialSession::open(const std::function<Status(std::stop_token)>& start) {
  if (core_.state() == DeviceState::Ready || core_.state() == DeviceState::Busy) return OkStatus();
  std::stop_token cancel;
  {
    std::lock_guard lock(stop_mutex_);
    open_stop_ = std::stop_source();
    cancel = open_stop_.get_token();
  }
  std::lock_guard io(io_mutex_);
  if (core_.state() == DeviceState::Ready) return OkStatus();  // another open() won
  status_.setPhase(OpenPhase::Connecting);
  Status st = connect(link_, opener_, endpoint_, core_.who());
  if (st.ok()) st = withEndpoint(start(cancel));
  if (st.ok() && cancel.stop_requested()) st = core_.error(Code::kAborted, "open cancelled");
  if (!st.ok()) {
    link_.detach();
    status_.publish(link_.stats());
    status_.setPhase(OpenPhase::Failed);
    core_.setState(stateAfterFailedOpen(st));
    return st;
  }
  if (opened_before_) ++link_.stats().reconnects;
  opened_before_ = true;
  status_.publish(link_.stats());
  status_.setPhase(OpenPhase::Ready);
  core_.setState(DeviceState::Ready);
  return OkStatus();
}

void SerialSession::close(const std::function<void()>& before_release) noexcept {
  cancelOpen();
  std::lock_guard io(io_mutex_);
  if (before_release && link_.attached()) before_release();
  link_.detach();
  status_.publish(link_.stats());
  status_.setPhase(OpenPhase::Closed);
  core_.setState(DeviceState::Closed);
}

}  // namespace mvhsi::drivers::transport
