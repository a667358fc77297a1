// SPDX-License-Identifier: Apache-2.0
#include "daemon/devices/device_manager.h"

namespace mvhsi::daemon {

using drivers::DeviceState;

DeviceManager::DeviceManager(std::unique_ptr<drivers::Rig> rig) : rig_(std::move(rig)) {}

DeviceManager::~DeviceManager() { rig_->closeAll(); }

Status DeviceManager::openAll() {
  std::string errors;
  for (drivers::DeviceRole role : rig_->roles()) {
    Status st = rig_->device(role)->open();
    if (!st.ok()) errors += (errors.empty() ? "" : "; ") + messageOf(st);
  }
  if (!errors.empty()) return absl::UnavailableError(errors);
  return OkStatus();
}

DeviceSnapshot DeviceManager::snapshot(drivers::DeviceRole role, bool with_properties) const {
  const drivers::Device* d = rig_->device(role);
  DeviceSnapshot s;
  s.role = role;
  s.info = d->info();
  s.state = d->state();
  s.in_use = captureActive();
  if (with_properties) {
    for (const auto& desc : d->properties().list()) {
      PropertySnapshot p;
      p.descriptor = desc;
      auto v = d->properties().get(desc.name);
      if (v.ok())
        p.value = *v;
      else
        p.error = messageOf(v.status());
      s.properties.push_back(std::move(p));
    }
  }
  return s;
}

std::vector<DeviceSnapshot> DeviceManager::list(bool with_properties) const {
  std::vector<DeviceSnapshot> out;
  for (drivers::DeviceRole role : rig_->roles()) out.push_back(snapshot(role, with_properties));
  return out;
}

StatusOr<drivers::DeviceRole> DeviceManager::find(const std::string& role) const {
  const std::optional<drivers::DeviceRole> r = drivers::parseDeviceRole(role);
  if (!r || !rig_->device(*r))
    return absl::NotFoundError(
        fmt::format("no device '{}' on this rig (configured: {})", role, drivers::roleNames(rig_->roles())));
  return *r;
}

StatusOr<DeviceSnapshot> DeviceManager::get(const std::string& role) const {
  MVHSI_ASSIGN_OR_RETURN(drivers::DeviceRole r, find(role));
  return snapshot(r, true);
}

StatusOr<PropertySnapshot> DeviceManager::setProperty(const std::string& role, const std::string& name,
                                                      const std::optional<drivers::PropertyValue>& value,
                                                      const std::string& text, bool capture_holds_rig) {
  MVHSI_ASSIGN_OR_RETURN(drivers::DeviceRole r, find(role));
  drivers::Device* d = rig_->device(r);
  const std::optional<drivers::PropertyDescriptor> desc = d->properties().find(name);
  if (!desc) {
    std::string known;
    for (const auto& p : d->properties().list()) known += (known.empty() ? "" : ", ") + p.name;
    return absl::NotFoundError(fmt::format("{}: no property '{}' (known: {})", role, name, known));
  }
  if (capture_holds_rig && !desc->settable_while_busy)
    return absl::FailedPreconditionError(fmt::format(
        "{}: a capture is running; '{}' can be changed between captures (or abort the capture first)", role,
        name));
  Status st = value ? d->properties().set(name, *value) : d->properties().setFromString(name, text);
  MVHSI_RETURN_IF_ERROR(st);
  PropertySnapshot p;
  p.descriptor = *d->properties().find(name);
  auto v = d->properties().get(name);
  if (v.ok()) p.value = *v;
  return p;
}

RigDevices DeviceManager::rigDevices() const {
  RigDevices d;
  d.white_target = rig_->whiteTarget();
  d.dslr = rig_->dslr();
  d.ccd = rig_->ccd();
  d.lctf = rig_->lctf();
  d.ol490 = rig_->ol490();
  d.lamp = rig_->lamp();
  d.rig_name = rig_->name();
  d.config_sha256 = rig_->configSha256();
  if (auto* world = rig_->world()) {
    d.scene = [world]() -> std::optional<std::pair<std::string, double>> {
      return std::make_pair(world->renderer().sceneName(), world->sceneTimeS());
    };
  }
  return d;
}

}  // namespace mvhsi::daemon
