// SPDX-License-Identifier: Apache-2.0
// `board_flat`: one shot of a flat board at a given tilt and offset.
#include "sim/scene_builders/boards.h"

namespace mvhsi::sim {

Status buildBoardFlat(BuildContext& b) {
  const ParamSet& p = b.p;
  const BoardGeometry g = boardGeometry(p);
  const double zt = b.rc.target_distance_mm;
  const BoardPose pose = flatPose(p, zt, p.number("offset_z_mm"), g, true);
  if (!boardBeyondTube(b.rc, b.rig, g, pose)) {
    return absl::InvalidArgumentError(fmt::format(
        "{}: the board reaches into the mirror tube; move it further (offset_z_mm) or tilt it less",
        b.out->name));
  }
  auto scene = std::make_shared<Scene>();
  const int m = scene->addMaterial(boardMaterial(
      p, g.square_mm, g.cols, g.rows, paperGrain(uint64_t(p.integer("seed")) + 202), Vec2(3.1, 7.7)));
  const int obj = addBoard(scene.get(), g, pose, m);
  addBackground(scene.get(), zt + p.number("background_z_mm"), 2000, 0.03, "black_cloth");
  b.out->shots.push_back({"shot", scene, boardTruth(b.rig, *scene, obj, g, pose)});
  b.out->spectral = false;
  return OkStatus();
}

}  // namespace mvhsi::sim
