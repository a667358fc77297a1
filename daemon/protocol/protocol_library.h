// SPDX-License-Identifier: Apache-2.0
// The protocols shipped with the daemon (daemon/protocols/*.yaml, embedded at build time): `occlusion` (the
// paper's arterial occlusion test) and `blood-phantom` (its seven-recipe phantom series).
#pragma once

#include <string>
#include <vector>

#include "daemon/protocol/protocol.h"

namespace mvhsi::daemon::protocol {

// Every shipped protocol, parsed (a shipped file that does not parse is a build bug: Internal).
StatusOr<std::vector<Protocol>> shippedProtocols();
// NotFound naming the shipped ones.
StatusOr<Protocol> shippedProtocol(const std::string& name);

}  // namespace mvhsi::daemon::protocol
