// SPDX-License-Identifier: Apache-2.0
#include "drivers/rig/rig.h"

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "drivers/simulation/sim_white_target.h"

namespace mvhsi::drivers {

void BackendRegistry::add(DeviceKind kind, std::string backend, DeviceCreator creator, bool simulated) {
  entries_[{kind, std::move(backend)}] = Entry{std::move(creator), simulated};
}

const BackendRegistry::Entry* BackendRegistry::find(DeviceKind kind, const std::string& backend) const {
  auto it = entries_.find({kind, backend});
  return it == entries_.end() ? nullptr : &it->second;
}

std::vector<std::string> BackendRegistry::backends(DeviceKind kind) const {
  std::vector<std::string> out;
  for (const auto& [key, e] : entries_)
    if (key.first == kind) out.push_back(key.second);
  return out;
}

BackendRegistry builtinBackends() {
  BackendRegistry registry;
  registerSimBackends(registry);
  registerFrameCameraBackends(registry);
  registerGphoto2GpioBackends(registry);
  registerSerialBackends(registry);
  return registry;
}

Rig::~Rig() { closeAll(); }

std::vector<DeviceRole> Rig::roles() const {
  std::vector<DeviceRole> out;
  for (const auto& [role, d] : devices_) out.push_back(role);  // the map is in rigRoles() order
  return out;
}

Device* Rig::device(DeviceRole role) const {
  auto it = devices_.find(role);
  return it == devices_.end() ? nullptr : it->second.get();
}

StillCamera* Rig::dslr() const { return dynamic_cast<StillCamera*>(device(DeviceRole::Dslr)); }
FrameCamera* Rig::ccd() const { return dynamic_cast<FrameCamera*>(device(DeviceRole::Ccd)); }
TunableFilter* Rig::lctf() const { return dynamic_cast<TunableFilter*>(device(DeviceRole::Lctf)); }
LightSource* Rig::ol490() const { return dynamic_cast<LightSource*>(device(DeviceRole::Ol490)); }
LightSource* Rig::lamp() const { return dynamic_cast<LightSource*>(device(DeviceRole::Lamp)); }
Trigger* Rig::trigger() const { return dynamic_cast<Trigger*>(device(DeviceRole::Trigger)); }

Status Rig::openAll() {
  Status first;
  for (DeviceRole role : roles()) {
    Status st = device(role)->open();
    if (!st.ok() && first.ok()) first = st;
  }
  return first;
}

void Rig::closeAll() noexcept {
  for (auto& [role, d] : devices_) d->close();
}

StatusOr<YAML::Node> parseYaml(const std::string& text, const std::string& file) {
  try {
    YAML::Node root = YAML::Load(text);
    if (root.IsNull()) return YAML::Node(YAML::NodeType::Map);
    if (!root.IsMap())
      return absl::InvalidArgumentError(
          fmt::format("{}: the top level must be a mapping (rig:, devices:, …)", file));
    return root;
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError(
        fmt::format("{}:{}:{}: YAML syntax error: {}", file, e.mark.line + 1, e.mark.column + 1, e.msg));
  }
}

StatusOr<YAML::Node> loadYamlFile(const std::filesystem::path& path, std::string* text) {
  auto content = readFile(path);
  if (!content.ok()) return annotate(content.status(), "rig config");
  if (text) *text = *content;
  return parseYaml(*content, path.filename().string());
}

StatusOr<std::unique_ptr<Rig>> buildRig(const YAML::Node& root, const std::string& file,
                                        const std::filesystem::path& config_dir, const RigOptions& options) {
  if (!options.clock) return absl::InternalError("buildRig: no clock");
  const BackendRegistry default_backends = options.backends ? BackendRegistry() : builtinBackends();
  const BackendRegistry& backends = options.backends ? *options.backends : default_backends;
  const simulation::RendererRegistry default_renderers =
      options.renderers ? simulation::RendererRegistry() : builtinRenderers();
  const simulation::RendererRegistry& renderers = options.renderers ? *options.renderers : default_renderers;

  ParamReader top(root, file, "");
  for (const auto& k : options.other_top_level_keys) top.markUsed(k);
  std::unique_ptr<Rig> rig(new Rig());
  rig->config_file_ = file;
  rig->config_sha256_ = sha256Hex(options.config_text);

  ParamReader rig_section = top.child("rig");
  rig->name_ = rig_section.text("name", "rig");
  rig_section.text("description", "");
  MVHSI_RETURN_IF_ERROR(rig_section.finish());

  // Which roles are configured, and with which backend.
  const YAML::Node devices = top.raw("devices");
  if (!devices || devices.IsNull() || !devices.IsMap() || devices.size() == 0)
    return absl::InvalidArgumentError(fmt::format(
        "{}: 'devices' must map roles (dslr, ccd, lctf, ol490, lamp, trigger) to a backend and parameters",
        file));
  bool any_simulated = false;
  for (const auto& kv : devices) {
    const std::string role = kv.first.Scalar();
    const std::optional<DeviceRole> parsed = parseDeviceRole(role);
    if (!parsed) {
      std::string known;
      for (const RoleInfo& r : rigRoles()) known += (known.empty() ? "" : ", ") + std::string(r.name);
      return absl::InvalidArgumentError(fmt::format("{}:{}: devices.{}: unknown role '{}' (known: {})", file,
                                                    kv.first.Mark().line + 1, role, role, known));
    }
    const RoleInfo* info = &roleInfo(*parsed);
    ParamReader p(kv.second, file, "devices." + role);
    const std::string backend = p.text("backend", "");
    MVHSI_RETURN_IF_ERROR(p.status());
    const auto* entry = backends.find(info->kind, backend);
    if (!entry) {
      std::string known;
      for (const auto& b : backends.backends(info->kind)) known += (known.empty() ? "" : ", ") + b;
      return absl::InvalidArgumentError(
          fmt::format("{} {} (known for a {}: {})", p.where("backend"),
                      backend.empty() ? "is missing" : fmt::format("'{}' is not a known backend", backend),
                      toString(info->kind), known));
    }
    any_simulated = any_simulated || entry->simulated;
  }

  ParamReader sim = top.child("simulation");
  std::vector<std::string> renderer_choices = renderers.names();
  renderer_choices.push_back("auto");
  if (std::find(renderer_choices.begin(), renderer_choices.end(), "rig") == renderer_choices.end())
    renderer_choices.push_back("rig");  // valid name; creating it gives the "not built" error below
  std::string renderer = sim.text("renderer", "auto", renderer_choices);
  simulation::RendererConfig renderer_config;
  renderer_config.params = sim.textMap("renderer_params");
  renderer_config.seed = uint64_t(sim.integer("seed", 1, 0));
  renderer_config.config_dir = config_dir;
  const std::string scene = sim.text("scene", "");
  const auto scene_params = sim.textMap("scene_params");
  const bool zero_latency = options.force_zero_latency || sim.flag("zero_latency", false);
  MVHSI_RETURN_IF_ERROR(sim.finish());
  if (!options.renderer_override.empty()) renderer = options.renderer_override;
  if (renderer == "auto") renderer = renderers.has("rig") ? "rig" : "synthetic";

  if (any_simulated) {
    renderer_config.name = renderer;
    auto r = renderers.create(renderer_config);
    if (!r.ok()) return annotate(r.status(), sim.where("renderer"));
    rig->renderer_name_ = renderer;
    rig->world_ = std::make_unique<simulation::SimWorld>(std::move(*r), *options.clock, renderer_config.seed);
    rig->white_target_ = std::make_unique<simulation::SimWhiteTarget>(*rig->world_);
    if (!scene.empty()) {
      Status st = rig->world_->loadScene(scene, scene_params);
      if (!st.ok()) return annotate(st, sim.where("scene"));
    }
  }

  const BackendContext context{*options.clock, rig->world_.get(), zero_latency, options.operator_prompter};
  for (const RoleInfo& info : rigRoles()) {
    const std::string name(info.name);
    const YAML::Node node = static_cast<const YAML::Node&>(devices)[name];
    if (!node) continue;
    ParamReader p(node, file, "devices." + name);
    const std::string backend = p.text("backend", "");
    const auto* entry = backends.find(info.kind, backend);
    auto device = entry->creator(info.role, p, context);
    MVHSI_RETURN_IF_ERROR(p.finish());  // a bad or unknown parameter (its message names file, line and key)
    if (!device.ok()) return annotate(device.status(), fmt::format("{}: devices.{}", file, name));
    rig->devices_[info.role] = std::move(*device);
  }
  MVHSI_RETURN_IF_ERROR(top.finish());
  return rig;
}

StatusOr<std::unique_ptr<Rig>> loadRig(const std::filesystem::path& path, const RigOptions& options) {
  std::string text;
  MVHSI_ASSIGN_OR_RETURN(YAML::Node root, loadYamlFile(path, &text));
  RigOptions o = options;
  o.config_text = text;
  return buildRig(root, path.filename().string(), path.parent_path(), o);
}

}  // namespace mvhsi::drivers
