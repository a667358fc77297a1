// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/operator_prompts.h"

#include <fmt/format.h>

namespace mvhsi::daemon {

Status OperatorPrompts::ask(const std::string& owner, const std::string& action, const std::string& text,
                            const Announce& announce, std::stop_token cancel) {
  OperatorPrompt prompt;
  {
    std::lock_guard lock(mutex_);
    prompt = OperatorPrompt{next_id_++, owner, action, text};
    pending_[prompt.id] = prompt;
  }
  if (announce) announce(prompt);
  std::unique_lock lock(mutex_);
  const bool answered = cv_.wait(lock, cancel, [&] { return pending_.count(prompt.id) == 0; });
  if (answered) return OkStatus();
  pending_.erase(prompt.id);
  return absl::AbortedError(fmt::format("cancelled while waiting for the operator to {}", text));
}

StatusOr<OperatorPrompt> OperatorPrompts::acknowledge(const std::string& owner, uint64_t id) {
  OperatorPrompt acknowledged;
  {
    std::lock_guard lock(mutex_);
    std::vector<uint64_t> candidates;
    for (const auto& [pid, p] : pending_)
      if ((id == 0 || pid == id) && (owner.empty() || p.owner == owner)) candidates.push_back(pid);
    if (candidates.empty())
      return absl::NotFoundError(id == 0 ? fmt::format("nothing waits for the operator{}",
                                                       owner.empty() ? "" : " in capture " + owner)
                                         : fmt::format("no pending prompt {}", id));
    if (candidates.size() > 1)
      return absl::FailedPreconditionError(
          fmt::format("{} prompts are pending; name the capture or the prompt (mvhsictl ack ID --prompt N)",
                      candidates.size()));
    acknowledged = pending_[candidates[0]];
    pending_.erase(candidates[0]);
  }
  cv_.notify_all();
  return acknowledged;
}

std::vector<OperatorPrompt> OperatorPrompts::pending() const {
  std::lock_guard lock(mutex_);
  std::vector<OperatorPrompt> out;
  for (const auto& [id, p] : pending_) out.push_back(p);
  return out;
}

}  // namespace mvhsi::daemon
