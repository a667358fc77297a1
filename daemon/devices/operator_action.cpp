// SPDX-License-Identifier: Apache-2.0
#include "daemon/devices/operator_action.h"

namespace mvhsi::daemon {

std::string toString(const OperatorAction& action) {
  switch (action.kind) {
    case OperatorActionKind::PlaceWhiteTile:
      return "place_white_tile";
    case OperatorActionKind::RemoveWhiteTile:
      return "remove_white_tile";
    case OperatorActionKind::CapLens:
      return "cap_lens";
    case OperatorActionKind::UncapLens:
      return "uncap_lens";
    case OperatorActionKind::SwitchDevice:
      return "device:" + action.device_id;
  }
  return "unknown";
}

}  // namespace mvhsi::daemon
