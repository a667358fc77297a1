// SPDX-License-Identifier: Apache-2.0
// `board_poses`: a calibration set, one board shot per pose, poses drawn at random inside the given ranges
// until enough of them show the whole board in the views the calibration needs.
#include <cmath>

#include "sim/random.h"
#include "sim/scene_builders/boards.h"

namespace mvhsi::sim {

namespace {

// Every corner of the board projects at least 20 px inside the image of the bare camera.
bool insideCentreView(const CameraModel& cam, const std::vector<Vec3>& pts) {
  for (const auto& q : pts) {
    Vec2 px;
    if (!cam.project(q, &px) || px.x() < 20 || px.y() < 20 || px.x() > cam.width - 21 ||
        px.y() > cam.height - 21)
      return false;
  }
  return true;
}

}  // namespace

Status buildBoardPoses(BuildContext& b) {
  const ParamSet& p = b.p;
  const BoardGeometry g = boardGeometry(p);
  const double s = g.square_mm;
  const int cols = g.cols, rows = g.rows, count = p.integer("count");
  const bool stereo = p.text("visibility") == "stereo";
  const bool tube = b.rc.tube.present;
  const double zt = b.rc.target_distance_mm;
  double zmin = p.number("z_min_mm"), zmax = p.number("z_max_mm");
  double bg = p.number("background_z_mm");
  if (tube) {  // relative to the target plane inside the working volume
    zmin += zt;
    zmax += zt;
    bg += zt;
  }
  if (zmax < zmin) return absl::InvalidArgumentError(fmt::format("{}: z_max_mm < z_min_mm", b.out->name));
  const double xy = p.number("xy_range_mm");
  const double tilt_max = p.number("max_tilt_deg") * kDeg, roll_max = p.number("max_roll_deg") * kDeg;
  SplitMix rng(uint64_t(p.integer("seed")) * 7919 + 17);
  auto grain = paperGrain(uint64_t(p.integer("seed")) + 101);
  const Vec2 board_centre((cols - 1) * s / 2, (rows - 1) * s / 2);
  int made = 0;
  for (int attempt = 0; attempt < 20000 && made < count; ++attempt) {
    const double tilt = tilt_max * std::sqrt(rng.uniform());
    const double az = rng.uniform(0, 2 * M_PI);
    const Mat3 r = (Eigen::AngleAxisd(tilt, Vec3(std::cos(az), std::sin(az), 0.0)) *
                    Eigen::AngleAxisd(rng.uniform(-roll_max, roll_max), Vec3::UnitZ()))
                       .toRotationMatrix();
    const Vec3 centre(rng.uniform(-xy / 2, xy / 2), rng.uniform(-xy / 2, xy / 2), rng.uniform(zmin, zmax));
    const BoardPose pose{r, centre - r * Vec3(board_centre.x(), board_centre.y(), 0.0)};
    if (!boardBeyondTube(b.rc, b.rig, g, pose)) continue;
    // A quick check before building the scene.
    if (!insideCentreView(b.rc.dslr.camera, boardCorners(g, pose))) continue;
    auto scene = std::make_shared<Scene>();
    const int mat_id = scene->addMaterial(
        boardMaterial(p, s, cols, rows, grain, Vec2(rng.uniform(0, 40), rng.uniform(0, 40))));
    const int obj = addBoard(scene.get(), g, pose, mat_id);
    addBackground(scene.get(), bg, 2000, tube ? 0.03 : 0.35, tube ? "black_cloth" : "wall");
    nlohmann::json truth = boardTruth(b.rig, *scene, obj, g, pose);
    const auto& views = truth["corners_in_views"];
    auto full = [&](int id) {
      for (const auto& v : views)
        if (v["id"] == id) return v["visible"].get<int>() == cols * rows;
      return false;
    };
    const bool ok = stereo ? (full(0) && full(1) && full(2) && (full(3) || full(4))) : full(0);
    if (!ok) continue;
    truth["pose_index"] = made;
    b.out->shots.push_back({fmt::format("pose_{:02d}", made), scene, truth});
    ++made;
  }
  if (made < count) {
    return absl::InvalidArgumentError(
        fmt::format("{}: found only {} of {} board poses satisfying visibility '{}' in 20000 tries; widen "
                    "the pose ranges or use a smaller board",
                    b.out->name, made, count, p.text("visibility")));
  }
  b.out->spectral = false;
  return OkStatus();
}

}  // namespace mvhsi::sim
