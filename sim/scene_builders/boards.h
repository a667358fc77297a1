// SPDX-License-Identifier: Apache-2.0
// Flat printed checkerboards for the calibration scenes: their paper, placement and ground truth.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>

#include "sim/scene_builders/builder.h"

namespace mvhsi::sim {

// A board of cols × rows inner corners (squares_x = cols + 1), with a white margin around the squares.
struct BoardGeometry {
  double square_mm = 0;
  int cols = 0, rows = 0;
  double margin_mm = 0;
};
// From the parameters square_mm, cols, rows and margin_mm.
BoardGeometry boardGeometry(const ParamSet& p);

// The board's frame in the camera: X_cam = r·(x, y, 0) + origin, origin at the first inner corner.
struct BoardPose {
  Mat3 r;
  Vec3 origin;
};

// Matte laser-printed paper's grain (tile 41 mm).
std::shared_ptr<NoiseTexture> paperGrain(uint64_t seed);
Material boardMaterial(const ParamSet& p, double square_mm, int cols, int rows,
                       const std::shared_ptr<NoiseTexture>& grain, const Vec2& grain_offset);
// Adds the board as a rectangle; returns the object index.
int addBoard(Scene* scene, const BoardGeometry& g, const BoardPose& pose, int material);
std::vector<Vec3> boardCorners(const BoardGeometry& g, const BoardPose& pose);
// Pose, plane and corners (3-D and in every view) of a board object.
nlohmann::json boardTruth(const Rig& rig, const Scene& scene, int object, const BoardGeometry& g,
                          const BoardPose& pose);
// Whether the whole board lies at least 1 mm beyond the tube's far end (without a tube: 20 mm in front of
// the camera).
bool boardBeyondTube(const RigConfig& c, const Rig& rig, const BoardGeometry& g, const BoardPose& pose);
// The board centred on the axis at depth zt + dz, tilted by tilt_x_deg, tilt_y_deg and roll_deg, moved by
// offset_x_mm and offset_y_mm when `has_offsets`.
BoardPose flatPose(const ParamSet& p, double zt, double dz, const BoardGeometry& g, bool has_offsets);

}  // namespace mvhsi::sim
