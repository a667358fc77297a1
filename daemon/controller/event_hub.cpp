// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/event_hub.h"

#include <algorithm>

namespace mvhsi::daemon {

uint64_t EventHub::subscribe(const std::string& capture_id, Callback callback, Replay replay) {
  std::lock_guard lock(mutex_);
  const uint64_t token = next_++;
  if (auto it = history_.find(capture_id); it != history_.end() && replay == Replay::History)
    for (const DaemonEvent& e : it->second) callback(e);
  subs_[token] = Sub{capture_id, std::move(callback)};
  return token;
}

void EventHub::unsubscribe(uint64_t token) {
  std::lock_guard lock(mutex_);
  subs_.erase(token);
}

std::vector<DaemonEvent>& EventHub::historyOf(const std::string& capture_id) {
  auto it = history_.find(capture_id);
  if (it != history_.end()) return it->second;
  order_.push_back(capture_id);
  if (order_.size() > kCapturesKept) {
    history_.erase(order_.front());
    order_.pop_front();
  }
  return history_[capture_id];
}

void EventHub::publish(const DaemonEvent& event) {
  std::lock_guard lock(mutex_);
  std::vector<DaemonEvent>& history = historyOf(event.capture_id);
  // Progress lines of a long processing run are not all worth replaying: keep the newest.
  if (event.type == DaemonEvent::Type::ProcessingProgress && !history.empty() &&
      history.back().type == DaemonEvent::Type::ProcessingProgress)
    history.back() = event;
  else
    history.push_back(event);
  for (auto& [token, sub] : subs_)
    if (sub.capture_id == event.capture_id) sub.callback(event);
}

void EventHub::beginProcessing(const std::string& capture_id, const DaemonEvent& finished) {
  using T = DaemonEvent::Type;
  std::lock_guard lock(mutex_);
  std::vector<DaemonEvent>& history = historyOf(capture_id);
  std::erase_if(history, [](const DaemonEvent& e) {
    return e.type == T::ProcessingStarted || e.type == T::ProcessingProgress ||
           e.type == T::ProcessingFinished;
  });
  auto it = std::find_if(history.begin(), history.end(),
                         [](const DaemonEvent& e) { return e.type == T::CaptureFinished; });
  if (it == history.end()) it = history.insert(history.end(), finished);
  it->processing_follows = true;
}

bool EventHub::hasHistory(const std::string& capture_id) const {
  std::lock_guard lock(mutex_);
  return history_.count(capture_id) > 0;
}

}  // namespace mvhsi::daemon
