// SPDX-License-Identifier: Apache-2.0
#include "daemon/devices/device_manager.h"

#include <algorithm>

namespace mvhsi::daemon {

using drivers::DeviceState;

DeviceManager::DeviceManager(std::unique_ptr<drivers::Rig> rig, Clock& clock, ReconnectPolicy policy)
    : rig_(std::move(rig)), clock_(clock) {
  for (drivers::DeviceRole role : rig_->roles())
    supervisors_[role] = std::make_unique<DeviceSupervisor>(role, *rig_->device(role), clock, policy,
                                                            [this](const DeviceEvent& e) { onEvent(e); });
}

DeviceManager::~DeviceManager() {
  supervisors_.clear();
  rig_->closeAll();
}

void DeviceManager::start() {
  for (auto& [role, s] : supervisors_) s->start();
}

void DeviceManager::setEventListener(std::function<void(const DeviceEvent&)> listener) {
  std::lock_guard lock(listener_mutex_);
  listener_ = std::move(listener);
}

void DeviceManager::onEvent(const DeviceEvent& event) {
  std::function<void(const DeviceEvent&)> listener;
  {
    std::lock_guard lock(listener_mutex_);
    listener = listener_;
  }
  if (listener) listener(event);
}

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
  s.connection = supervisors_.at(role)->status();
  if (s.connection.next_attempt && s.connection.connection != Connection::Connected)
    s.next_attempt_in_s =
        std::max(0.0, std::chrono::duration<double>(*s.connection.next_attempt - clock_.now()).count());
  s.transport = d->transportStatistics();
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
  d.trigger = rig_->trigger();
  d.dark_needs_cap = d.ccd && !rig_->simulated(drivers::DeviceRole::Ccd);
  d.reopen = [this](drivers::Device& device) -> Status {
    const std::optional<drivers::DeviceRole> role = drivers::parseDeviceRole(device.info().id);
    auto it = role ? supervisors_.find(*role) : supervisors_.end();
    return it == supervisors_.end() ? device.open() : it->second->ensureOpen();
  };
  // The simulated scene is worth recording only when a simulated camera pictured it.
  auto* world = rig_->world();
  if (world && (rig_->simulated(drivers::DeviceRole::Ccd) || rig_->simulated(drivers::DeviceRole::Dslr))) {
    d.scene = [world]() -> std::optional<std::pair<std::string, double>> {
      return std::make_pair(world->renderer().sceneName(), world->sceneTimeS());
    };
  }
  return d;
}

}  // namespace mvhsi::daemon
