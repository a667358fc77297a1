// SPDX-License-Identifier: Apache-2.0
// What only a person at the rig can do — place the white tile, cap the lens — asked by a capture (and, once
// it exists, by a protocol run) and acknowledged from a client (mvhsictl ack, the AcknowledgePrompt RPC).
// ask() announces the prompt through the asker's own events and blocks until it is acknowledged or the
// asker is cancelled: an operator may take as long as they need.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::daemon {

struct OperatorPrompt {
  uint64_t id = 0;
  std::string owner;   // who asks: a capture id
  std::string action;  // "place_white_tile", "remove_white_tile", "cap_lens"
  std::string text;    // what to do, as the operator reads it
};

class OperatorPrompts {
 public:
  using Announce = std::function<void(const OperatorPrompt&)>;

  // Announces the prompt, then blocks until acknowledge() (OK) or `cancel` (Aborted).
  Status ask(const std::string& owner, const std::string& action, const std::string& text,
             const Announce& announce, std::stop_token cancel);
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

}  // namespace mvhsi::daemon
