// SPDX-License-Identifier: Apache-2.0
// Chooses the SceneRenderer of a simulated rig by name (rig config: simulation.renderer).
//   "synthetic": SyntheticRenderer (always built).
//   "rig":       the physically based RigRenderer of sim/, registered by the target mvhsi_sim_rig_renderer
//                through registerRigRenderer() below when that target is built.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "drivers/simulation/scene_renderer.h"

namespace mvhsi::drivers::simulation {

struct RendererConfig {
  std::string name;                           // "synthetic" | "rig"
  std::map<std::string, std::string> params;  // simulation.renderer_params, as text
  std::filesystem::path config_dir;           // directory of the rig config (relative paths resolve here)
  uint64_t seed = 0;
};

using RendererFactory = std::function<StatusOr<std::unique_ptr<SceneRenderer>>(const RendererConfig&)>;

class RendererRegistry {
 public:
  void add(std::string name, RendererFactory factory);
  bool has(const std::string& name) const;
  std::vector<std::string> names() const;
  // NotFound naming the known renderers; otherwise the factory's result.
  StatusOr<std::unique_ptr<SceneRenderer>> create(const RendererConfig& config) const;

 private:
  std::map<std::string, RendererFactory> factories_;
};

// Registers "synthetic".
void registerSyntheticRenderer(RendererRegistry& registry);

// Registers "rig". Declared here, defined by mvhsi_sim_rig_renderer (sim/: the physically based RigRenderer);
// called only when that target is built (drivers/rig/builtin_renderers.cpp, MVHSI_HAVE_RIG_RENDERER).
void registerRigRenderer(RendererRegistry& registry);

}  // namespace mvhsi::drivers::simulation
