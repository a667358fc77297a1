// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/serial_session.h"

namespace mvhsi::drivers::transport {

using Code = absl::StatusCode;

SerialSession::SerialSession(Clock& clock, SerialEndpoint endpoint, SerialPortOpener opener, std::string who,
                             StateSetter set_state)
    : endpoint_(std::move(endpoint)),
      opener_(std::move(opener)),
      who_(std::move(who)),
      set_state_(std::move(set_state)),
      link_(clock) {}

Status SerialSession::check(Status st) {
  status_.publish(link_.stats());
  if (st.code() == Code::kUnavailable) {
    link_.detach();
    set_state_(DeviceState::Disconnected);
  }
  return st;
}

Status SerialSession::withEndpoint(Status st) const {
  if (st.code() != Code::kUnavailable || endpoint_.port_where.empty()) return st;
  // A device that does not answer: say which config key names the port, so the user knows where to look.
  std::string message = messageOf(st);
  const std::string prefix = who_ + ": ";
  if (message.rfind(prefix, 0) == 0) message.erase(0, prefix.size());
  return Status(st.code(),
                fmt::format("{}{} ({}): {}", prefix, endpoint_.port_where, endpoint_.port, message));
}

Status SerialSession::open(std::stop_token cancel, const std::function<Status(std::stop_token)>& start) {
  std::lock_guard io(io_mutex_);
  status_.setPhase(OpenPhase::Connecting);
  Status st = connect(link_, opener_, endpoint_, who_);
  if (st.ok()) st = withEndpoint(start(cancel));
  if (st.ok() && cancel.stop_requested())
    st = Status(Code::kAborted, fmt::format("{}: open cancelled", who_));
  if (!st.ok()) {
    link_.detach();
    status_.publish(link_.stats());
    status_.setPhase(OpenPhase::Failed);
    set_state_(stateAfterFailedOpen(st));
    return st;
  }
  if (opened_before_) ++link_.stats().reconnects;
  opened_before_ = true;
  status_.publish(link_.stats());
  status_.setPhase(OpenPhase::Ready);
  return OkStatus();
}

void SerialSession::close(const std::function<void()>& before_release) noexcept {
  std::lock_guard io(io_mutex_);
  if (before_release && link_.attached()) before_release();
  link_.detach();
  status_.publish(link_.stats());
  status_.setPhase(OpenPhase::Closed);
}

}  // namespace mvhsi::drivers::transport
