// SPDX-License-Identifier: Apache-2.0
// What the rig asks the operator to do by hand: the capture's own prompts (the white tile, the lens cap) and
// a device's (a manual lamp to be switched). An enum inside the daemon; its name (toString) only on the wire
// (`prompt_action`) and in logs.
#pragma once

#include <string>

namespace mvhsi::daemon {

enum class OperatorActionKind { PlaceWhiteTile, RemoveWhiteTile, CapLens, UncapLens, SwitchDevice };

struct OperatorAction {
  OperatorActionKind kind = OperatorActionKind::PlaceWhiteTile;
  std::string device_id{};  // SwitchDevice: the device's role ("lamp")
  bool operator==(const OperatorAction&) const = default;
};

// "place_white_tile", "remove_white_tile", "cap_lens", "uncap_lens", "device:<id>" (docs/api.md).
std::string toString(const OperatorAction& action);

}  // namespace mvhsi::daemon
