// SPDX-License-Identifier: Apache-2.0
// Who may call what: every RPC mvhsid serves, with the role it needs, whether it changes something (and so
// goes to the audit log) and which request fields the audit log records. The one table of access rules; the
// auth processor, the audit interceptor, docs/security.md and the tests all read it.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::daemon {

// Each role includes the ones below it.
enum class Role { Viewer = 1, Operator = 2, Admin = 3 };
std::string_view toString(Role role);
StatusOr<Role> parseRole(std::string_view text);
inline bool grants(Role held, Role needed) { return static_cast<int>(held) >= static_cast<int>(needed); }

struct RpcRule {
  std::string_view method;   // as in the HTTP/2 :path: "/mvhsi.v1.Captures/StartCapture"
  std::optional<Role> role;  // std::nullopt: open to anyone (health checks)
  bool audited = false;      // it changes something or drives the hardware; every refusal is audited anyway
  std::string_view key_fields;  // comma-separated fields of the request the audit log records
};

std::span<const RpcRule> rpcRules();
// nullptr for a method the table does not know (refused).
const RpcRule* findRpcRule(std::string_view method);
std::vector<std::string> keyFields(const RpcRule& rule);

// "/mvhsi.v1.Captures/StartCapture" → "Captures/StartCapture" (for messages).
std::string_view shortMethod(std::string_view method);

}  // namespace mvhsi::daemon
