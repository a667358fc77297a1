// SPDX-License-Identifier: Apache-2.0
// `board_axial`: a flat board moved along the camera axis by a translation stage, one shot per position.
#include "sim/scene_builders/boards.h"

namespace mvhsi::sim {

Status buildBoardAxial(BuildContext& b) {
  const ParamSet& p = b.p;
  const BoardGeometry g = boardGeometry(p);
  const double zt = b.rc.target_distance_mm;
  auto grain = paperGrain(uint64_t(p.integer("seed")) + 303);
  nlohmann::json positions = nlohmann::json::array();
  for (int k = 0; k < p.integer("count"); ++k) {
    const double dz = p.number("start_mm") + k * p.number("step_mm");
    // The stage moves the board along the camera axis; the board keeps its orientation.
    const BoardPose pose = flatPose(p, zt, dz, g, false);
    if (!boardBeyondTube(b.rc, b.rig, g, pose)) {
      return absl::InvalidArgumentError(
          fmt::format("{}: position {} ({:+.3f} mm) reaches into the mirror tube", b.out->name, k, dz));
    }
    auto scene = std::make_shared<Scene>();
    const int m = scene->addMaterial(boardMaterial(p, g.square_mm, g.cols, g.rows, grain, Vec2(5.3, 1.9)));
    const int obj = addBoard(scene.get(), g, pose, m);
    addBackground(scene.get(), zt + p.number("background_z_mm"), 2000, 0.03, "black_cloth");
    nlohmann::json t = boardTruth(b.rig, *scene, obj, g, pose);
    t["stage_offset_mm"] = dz;
    t["position_index"] = k;
    positions.push_back({{"index", k}, {"stage_offset_mm", dz}, {"plane", t["plane"]}});
    b.out->shots.push_back({fmt::format("z_{:+.3f}mm", dz), scene, t});
  }
  b.out->truth["positions"] = positions;
  b.out->truth["translation_direction"] = vecJson(Vec3::UnitZ());
  b.out->spectral = false;
  return OkStatus();
}

}  // namespace mvhsi::sim
