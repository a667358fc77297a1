// SPDX-License-Identifier: Apache-2.0
// The roles of a rig's devices (paper §2.3). Inside the code a role is a DeviceRole; its name ("ccd") is what
// the rig config, the manifest and the API use.
#pragma once

#include <optional>
#include <string_view>
#include <vector>

#include "drivers/common/device.h"

namespace mvhsi::drivers {

enum class DeviceRole { Dslr, Ccd, Lctf, Ol490, Lamp, Trigger };

struct RoleInfo {
  DeviceRole role;
  std::string_view name;  // "dslr", "ccd", "lctf", "ol490", "lamp", "trigger"
  DeviceKind kind;
  std::string_view description;
};

// Every role, in the order the rig lists them.
const std::vector<RoleInfo>& rigRoles();
const RoleInfo& roleInfo(DeviceRole role);
std::string_view toString(DeviceRole role);
// std::nullopt for a name that is no role.
std::optional<DeviceRole> parseDeviceRole(std::string_view name);
// "dslr, ccd, lctf, ol490, lamp, trigger": for messages that list what is known.
std::string roleNames(const std::vector<DeviceRole>& roles);

}  // namespace mvhsi::drivers
