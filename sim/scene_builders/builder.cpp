// SPDX-License-Identifier: Apache-2.0
#include "sim/scene_builders/builder.h"

#include <array>
#include <cmath>
#include <sstream>

namespace mvhsi::sim {

namespace {

constexpr std::array<SceneBuilder, 7> kBuilders = {{
    {"board_poses", buildBoardPoses},
    {"board_flat", buildBoardFlat},
    {"board_axial", buildBoardAxial},
    {"board_cylinder", buildBoardCylinder},
    {"wound", buildWound},
    {"blood_phantom", buildPhantom},
    {"fingers", buildFingers},
}};

}  // namespace

std::span<const SceneBuilder> sceneBuilders() { return kBuilders; }

const SceneBuilder* findSceneBuilder(std::string_view name) {
  for (const auto& b : kBuilders)
    if (b.name == name) return &b;
  return nullptr;
}

StatusOr<std::vector<double>> parseList(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty()) continue;
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (end != item.c_str() + item.size() || !std::isfinite(v)) {
      return absl::InvalidArgumentError(fmt::format("{}: '{}' is not a number in '{}'", what, item, text));
    }
    out.push_back(v);
  }
  if (out.empty()) return absl::InvalidArgumentError(fmt::format("{}: empty list", what));
  return out;
}

Material matte(const std::string& name, double albedo) {
  Material m;
  m.name = name;
  m.kind = SpectralKind::Flat;
  m.albedo = albedo;
  return m;
}

void addBackground(Scene* scene, double z, double half, double albedo, const std::string& name) {
  const int m = scene->addMaterial(matte(name, albedo));
  scene->addObject(
      name, std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, z), -half, half, -half, half), m, false);
}

}  // namespace mvhsi::sim
