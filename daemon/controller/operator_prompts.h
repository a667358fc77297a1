// SPDX-License-Identifier: Apache-2.0
// What only a person at the rig can do — place the white tile, cap the lens, switch a manual lamp — asked by
// a capture, by a device (drivers::OperatorPrompter) or a protocol run, and acknowledged from a client
// (mvhsictl ack, the AcknowledgePrompt RPC). ask() announces the prompt through the asker's own events and
// blocks until it is acknowledged or the asker is cancelled: a capture's operator may take as long as they
// need; a device's request has the device's own deadline.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "daemon/devices/operator_action.h"
#include "drivers/light_source/operator_prompter.h"

namespace mvhsi::daemon {

struct OperatorPrompt {
  uint64_t id = 0;
  std::string owner;  // who asks: a capture id
  OperatorAction action;
  std::string text;  // what to do, as the operator reads it
};

class OperatorPrompts {
 public:
  using Announce = std::function<void(const OperatorPrompt&)>;

  // Announces the prompt, then blocks until acknowledge() (OK), `cancel` (Aborted) or, with a `timeout`,
  // until it passes (DeadlineExceeded; the prompt is withdrawn).
  Status ask(const std::string& owner, const OperatorAction& action, const std::string& text,
             const Announce& announce, std::stop_token cancel,
             std::optional<std::chrono::nanoseconds> timeout = std::nullopt);
  // Acknowledges prompt `id` of `owner`; id 0 = the one prompt `owner` waits for (owner empty: the one prompt
  // pending at all). NotFound when there is none, FailedPrecondition when it is ambiguous.
  StatusOr<OperatorPrompt> acknowledge(const std::string& owner, uint64_t id);
  std::vector<OperatorPrompt> pending() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable_any cv_;
  std::map<uint64_t, OperatorPrompt> pending_;
  uint64_t next_id_ = 1;
};

// The devices' way to the operator (the manual lamp's "switch it on"): asked through `prompts` with the
// action "device:<id>", owned by the capture running at the time, and announced by whoever routes it (the
// capture controller publishes it in that capture's events). Shared with the rig's backends, which may
// outlive the router: routing is set and cleared at run time.
class DevicePrompter final : public drivers::OperatorPrompter {
 public:
  explicit DevicePrompter(std::shared_ptr<OperatorPrompts> prompts) : prompts_(std::move(prompts)) {}
  const std::shared_ptr<OperatorPrompts>& prompts() const { return prompts_; }
  // `owner` names the asker (the running capture's id, "" when none); `announce` publishes the prompt.
  void route(std::function<std::string()> owner, OperatorPrompts::Announce announce);
  Status ask(const drivers::OperatorRequest& request, std::optional<std::chrono::nanoseconds> timeout,
             std::stop_token cancel) override;

 private:
  std::shared_ptr<OperatorPrompts> prompts_;
  std::mutex mutex_;
  std::function<std::string()> owner_;  // mutex_
  OperatorPrompts::Announce announce_;  // mutex_
};

}  // namespace mvhsi::daemon
