// SPDX-License-Identifier: Apache-2.0
#include "drivers/rig/device_role.h"

#include <string>

namespace mvhsi::drivers {

const std::vector<RoleInfo>& rigRoles() {
  static const std::vector<RoleInfo> kRoles = {
      {DeviceRole::Dslr, "dslr", DeviceKind::StillCamera, "multiview DSLR behind the mirror tube"},
      {DeviceRole::Ccd, "ccd", DeviceKind::FrameCamera, "cooled spectral CCD"},
      {DeviceRole::Lctf, "lctf", DeviceKind::TunableFilter, "liquid-crystal tunable filter (LCTF mode)"},
      {DeviceRole::Ol490, "ol490", DeviceKind::LightSource, "tunable light source (OL490 mode)"},
      {DeviceRole::Lamp, "lamp", DeviceKind::LightSource, "broadband lamp (LCTF mode)"},
      {DeviceRole::Trigger, "trigger", DeviceKind::Trigger, "GPIO trigger lines"},
  };
  return kRoles;
}

const RoleInfo& roleInfo(DeviceRole role) { return rigRoles()[size_t(role)]; }

std::string_view toString(DeviceRole role) { return roleInfo(role).name; }

std::optional<DeviceRole> parseDeviceRole(std::string_view name) {
  for (const RoleInfo& r : rigRoles())
    if (r.name == name) return r.role;
  return std::nullopt;
}

std::string roleNames(const std::vector<DeviceRole>& roles) {
  std::string out;
  for (DeviceRole r : roles) out += (out.empty() ? "" : ", ") + std::string(toString(r));
  return out;
}

}  // namespace mvhsi::drivers
