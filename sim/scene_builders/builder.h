// SPDX-License-Identifier: Apache-2.0
// The C++ side of the scene files: each file in sim/scenes/ names a builder (`builder: board_poses`), which
// makes the scene's shots and ground truth from the resolved parameters. One builder per file in this folder,
// listed in the registry (builder.cpp). Internal to mvhsi_sim.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "sim/frames.h"
#include "sim/scene_library.h"

namespace mvhsi::sim {

struct BuildContext {
  const ParamSet& p;
  const RigConfig& rc;
  const Rig& rig;
  SceneSetup* out;
};

struct SceneBuilder {
  std::string_view name;  // as the scene file's `builder:` names it
  Status (*build)(BuildContext&);
};

// The registered builders; null for an unknown name.
std::span<const SceneBuilder> sceneBuilders();
const SceneBuilder* findSceneBuilder(std::string_view name);

// The builders (one file each).
Status buildBoardPoses(BuildContext& b);
Status buildBoardFlat(BuildContext& b);
Status buildBoardAxial(BuildContext& b);
Status buildBoardCylinder(BuildContext& b);
Status buildWound(BuildContext& b);
Status buildPhantom(BuildContext& b);
Status buildFingers(BuildContext& b);

// Helpers the builders share.
// A comma-separated list of numbers (parameter `what`, for the message).
StatusOr<std::vector<double>> parseList(const std::string& text, const std::string& what);
Material matte(const std::string& name, double albedo);
// A matte square of side 2·half at depth z facing the camera, casting no shadows.
void addBackground(Scene* scene, double z, double half, double albedo, const std::string& name);

}  // namespace mvhsi::sim
