// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/operator_prompts.h"

#include <fmt/format.h>

namespace mvhsi::daemon {

Status OperatorPrompts::ask(const std::string& owner, const OperatorAction& action, const std::string& text,
                            const Announce& announce, std::stop_token cancel,
                            std::optional<std::chrono::nanoseconds> timeout) {
  OperatorPrompt prompt;
  {
    std::lock_guard lock(mutex_);
    prompt = OperatorPrompt{next_id_++, owner, action, text};
    pending_[prompt.id] = prompt;
  }
  if (announce) announce(prompt);
  std::unique_lock lock(mutex_);
  const auto answered = [&] { return pending_.count(prompt.id) == 0; };
  if (timeout ? cv_.wait_for(lock, cancel, *timeout, answered) : cv_.wait(lock, cancel, answered))
    return OkStatus();
  pending_.erase(prompt.id);
  if (cancel.stop_requested())
    return absl::AbortedError(fmt::format("cancelled while waiting for the operator to {}", text));
  return absl::DeadlineExceededError(fmt::format("the operator did not acknowledge \"{}\" within {:.0f} s",
                                                 text, std::chrono::duration<double>(*timeout).count()));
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

void DevicePrompter::route(std::function<std::string()> owner, OperatorPrompts::Announce announce) {
  std::lock_guard lock(mutex_);
  owner_ = std::move(owner);
  announce_ = std::move(announce);
}

Status DevicePrompter::ask(const drivers::OperatorRequest& request,
                           std::optional<std::chrono::nanoseconds> timeout, std::stop_token cancel) {
  std::function<std::string()> owner;
  OperatorPrompts::Announce announce;
  {
    std::lock_guard lock(mutex_);
    owner = owner_;
    announce = announce_;
  }
  if (!announce)
    return absl::UnavailableError(fmt::format("{}: nobody can be asked to \"{}\" (the daemon is not serving)",
                                              request.device_id, request.instruction));
  return prompts_->ask(owner ? owner() : std::string(),
                       OperatorAction{OperatorActionKind::SwitchDevice, request.device_id},
                       request.instruction, announce, std::move(cancel), timeout);
}

}  // namespace mvhsi::daemon
