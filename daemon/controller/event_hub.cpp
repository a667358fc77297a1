// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/event_hub.h"

namespace mvhsi::daemon {

uint64_t EventHub::subscribe(const std::string& capture_id, Callback callback) {
  std::lock_guard lock(mutex_);
  const uint64_t token = next_++;
  if (auto it = history_.find(capture_id); it != history_.end())
    for (const DaemonEvent& e : it->second) callback(e);
  subs_[token] = Sub{capture_id, std::move(callback)};
  return token;
}

void EventHub::unsubscribe(uint64_t token) {
  std::lock_guard lock(mutex_);
  subs_.erase(token);
}

void EventHub::publish(const DaemonEvent& event) {
  std::lock_guard lock(mutex_);
  auto it = history_.find(event.capture_id);
  if (it == history_.end() && event.capture_id == kDaemonChannel) {
    it = history_.emplace(event.capture_id, std::vector<DaemonEvent>{}).first;  // never evicted
  } else if (it == history_.end()) {
    order_.push_back(event.capture_id);
    if (order_.size() > kCapturesKept) {
      history_.erase(order_.front());
      order_.pop_front();
    }
    it = history_.emplace(event.capture_id, std::vector<DaemonEvent>{}).first;
  }
  // Progress lines of a long processing run are not all worth replaying: keep the newest.
  if (event.type == DaemonEvent::Type::ProcessingProgress && !it->second.empty() &&
      it->second.back().type == DaemonEvent::Type::ProcessingProgress)
    it->second.back() = event;
  else
    it->second.push_back(event);
  if (event.capture_id == kDaemonChannel && it->second.size() > kDaemonEventsKept)
    it->second.erase(it->second.begin());
  for (auto& [token, sub] : subs_)
    if (sub.capture_id == event.capture_id) sub.callback(event);
}

bool EventHub::hasHistory(const std::string& capture_id) const {
  std::lock_guard lock(mutex_);
  return history_.count(capture_id) > 0;
}

}  // namespace mvhsi::daemon
