// SPDX-License-Identifier: Apache-2.0
// A rig: the devices named by a rig config file, one per role, built by backend factories.
//
//   rig:        {name: simulated-rig}
//   simulation: {renderer: auto|synthetic|rig, renderer_params: {…}, seed: 1, scene: …, scene_params: {…},
//                zero_latency: false}
//   devices:
//     dslr:    {backend: sim, width: 4288, height: 2848, …}   # StillCamera
//     ccd:     {backend: sim, …}                               # FrameCamera
//     lctf:    {backend: sim, settle_ms: 50, …}                # TunableFilter
//     ol490:   {backend: sim, …}                               # LightSource (tunable)
//     lamp:    {backend: sim, …}                               # LightSource (broadband, LCTF mode)
//     trigger: {backend: sim, lines: […]}                      # Trigger
//
// Every backend's parameters are listed in docs/drivers.md. An unknown role, backend or parameter, or a bad
// value, is an InvalidArgument error naming the file, line, key and value.
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "drivers/common/device.h"
#include "drivers/common/white_target.h"
#include "drivers/frame_camera/frame_camera.h"
#include "drivers/light_source/light_source.h"
#include "drivers/light_source/operator_prompter.h"
#include "drivers/rig/device_role.h"
#include "drivers/rig/param_reader.h"
#include "drivers/simulation/renderer_registry.h"
#include "drivers/simulation/scene_renderer.h"
#include "drivers/still_camera/still_camera.h"
#include "drivers/trigger/trigger.h"
#include "drivers/tunable_filter/tunable_filter.h"

namespace mvhsi::drivers {

class Gphoto2Library;  // drivers/transport/gphoto2_camera.h
class GpioChips;       // drivers/transport/gpio_chip.h

struct BackendContext {
  Clock& clock;
  simulation::SimWorld* world = nullptr;  // set for simulated backends
  bool zero_latency = false;              // simulation.zero_latency (backends may override per device)
  std::shared_ptr<OperatorPrompter> operator_prompter;  // how a manual device asks the operator (may be null)
};

// Builds one device from its parameters. Must read every parameter it accepts through `params` (unknown ones
// are rejected afterwards) and return InvalidArgument via params.fail() for bad values. The device's id is
// the role's name (toString(role)).
using DeviceCreator = std::function<StatusOr<std::unique_ptr<Device>>(DeviceRole role, ParamReader& params,
                                                                      const BackendContext& context)>;

class BackendRegistry {
 public:
  // `simulated`: the backend needs the rig's SimWorld.
  void add(DeviceKind kind, std::string backend, DeviceCreator creator, bool simulated);
  struct Entry {
    DeviceCreator creator;
    bool simulated = false;
  };
  const Entry* find(DeviceKind kind, const std::string& backend) const;
  std::vector<std::string> backends(DeviceKind kind) const;

 private:
  std::map<std::pair<DeviceKind, std::string>, Entry> entries_;
};

// The simulated backends ("sim" for every kind).
void registerSimBackends(BackendRegistry& registry);
// The hardware frame cameras: "v4l2", and "aravis" when Aravis was found.
void registerFrameCameraBackends(BackendRegistry& registry);
// gphoto2 (StillCamera), gpiod (Trigger), gpio and manual (LightSource lamps): on the machine's libgphoto2
// and libgpiod where built; the ...On form takes the seams (a null one leaves its backends out), for tests.
void registerGphoto2GpioBackends(BackendRegistry& registry);
void registerGphoto2GpioBackendsOn(BackendRegistry& registry, std::shared_ptr<Gphoto2Library> gphoto2,
                                   std::shared_ptr<GpioChips> chips);
// The serial backends: varispec and kurios (TunableFilter), cornerstone (LightSource); ol490 is refused.
void registerSerialBackends(BackendRegistry& registry);
// Every backend this build has. Real-hardware backends (aravis, varispec, gphoto2, gpiod, v4l2) register
// here when they exist, each behind its library's pkg-config switch (cmake/MvhsiDependencies.cmake).
BackendRegistry builtinBackends();
// Every renderer this build has ("synthetic", plus "rig" when mvhsi_sim_rig_renderer is built).
simulation::RendererRegistry builtinRenderers();
// What simulation.renderer "auto" (the default) means in this build: "rig" when built, else "synthetic".
std::string defaultRendererName();

struct RigOptions {
  Clock* clock = nullptr;                      // required: every device waits on it
  bool force_zero_latency = false;             // benchmarks/tests: override the config
  std::string renderer_override;               // non-empty: replaces simulation.renderer
  std::set<std::string> other_top_level_keys;  // sections the caller parses (daemon: sequencer, storage, …)
  const BackendRegistry* backends = nullptr;   // default: builtinBackends()
  const simulation::RendererRegistry* renderers = nullptr;  // default: builtinRenderers()
  std::string config_text;  // the file's bytes, for configSha256() (loadRig sets it)
  std::shared_ptr<OperatorPrompter> operator_prompter;  // passed to the backends (the manual lamp)
};

class Rig {
 public:
  ~Rig();  // closes every device (safe state) before the world goes away

  const std::string& name() const { return name_; }
  const std::string& configFile() const { return config_file_; }
  const std::string& configSha256() const { return config_sha256_; }

  std::vector<DeviceRole> roles() const;  // configured roles, in rigRoles() order
  Device* device(DeviceRole role) const;
  StillCamera* dslr() const;
  FrameCamera* ccd() const;
  TunableFilter* lctf() const;
  LightSource* ol490() const;
  LightSource* lamp() const;
  Trigger* trigger() const;
  // The white-reference role: the SimWorld's tile on a simulated rig; null when the rig cannot place one.
  WhiteTarget* whiteTarget() const { return white_target_.get(); }

  // Null for a rig without simulated devices.
  simulation::SimWorld* world() const { return world_.get(); }
  std::string rendererName() const { return renderer_name_; }
  bool simulated() const { return world_ != nullptr; }

  // Opens every device; the first failure is returned, the others are still attempted.
  Status openAll();
  void closeAll() noexcept;

 private:
  friend StatusOr<std::unique_ptr<Rig>> buildRig(const YAML::Node&, const std::string&,
                                                 const std::filesystem::path&, const RigOptions&);
  Rig() = default;
  std::string name_;
  std::string config_file_;
  std::string config_sha256_;
  std::string renderer_name_;
  std::unique_ptr<simulation::SimWorld> world_;  // declared first: destroyed after the devices
  std::unique_ptr<WhiteTarget> white_target_;
  std::map<DeviceRole, std::unique_ptr<Device>> devices_;
};

// Builds the rig described by `root` (a parsed config file). `file` names it in messages; relative paths
// resolve against `config_dir`.
StatusOr<std::unique_ptr<Rig>> buildRig(const YAML::Node& root, const std::string& file,
                                        const std::filesystem::path& config_dir, const RigOptions& options);

// Reads and parses `path`; errors name the file (and the line for YAML syntax errors).
StatusOr<YAML::Node> loadYamlFile(const std::filesystem::path& path, std::string* text = nullptr);
StatusOr<YAML::Node> parseYaml(const std::string& text, const std::string& file);

// loadYamlFile + buildRig.
StatusOr<std::unique_ptr<Rig>> loadRig(const std::filesystem::path& path, const RigOptions& options);

}  // namespace mvhsi::drivers
