// SPDX-License-Identifier: Apache-2.0
#include "sim/scene_builders/boards.h"

namespace mvhsi::sim {

BoardGeometry boardGeometry(const ParamSet& p) {
  return {p.number("square_mm"), p.integer("cols"), p.integer("rows"), p.number("margin_mm")};
}

std::shared_ptr<NoiseTexture> paperGrain(uint64_t seed) {
  // Fibre/formation structure (~40 µm), toner/print texture (~0.15 mm) and formation "cloudiness" (~0.8 mm).
  return std::make_shared<NoiseTexture>(
      NoiseTexture::generate(1024, 0.04, {{0.04, 0.6}, {0.15, 0.5}, {0.8, 0.6}}, seed));
}

Material boardMaterial(const ParamSet& p, double square, int cols, int rows,
                       const std::shared_ptr<NoiseTexture>& grain, const Vec2& grain_offset) {
  Material m;
  m.name = "checkerboard";
  m.kind = SpectralKind::Flat;
  m.checker.square_mm = square;
  m.checker.squares_x = cols + 1;
  m.checker.squares_y = rows + 1;
  m.grain = grain;
  m.grain_contrast = p.number("board.grain_contrast");
  m.grain_offset = grain_offset;
  return m;
}

int addBoard(Scene* scene, const BoardGeometry& g, const BoardPose& pose, int material) {
  const double x0 = -g.square_mm - g.margin_mm, x1 = g.cols * g.square_mm + g.margin_mm;
  const double y0 = -g.square_mm - g.margin_mm, y1 = g.rows * g.square_mm + g.margin_mm;
  return scene->addObject("checkerboard", std::make_unique<RectShape>(pose.r, pose.origin, x0, x1, y0, y1),
                          material);
}

std::vector<Vec3> boardCorners(const BoardGeometry& g, const BoardPose& pose) {
  const double s = g.square_mm;
  std::vector<Vec3> pts;
  for (int j = 0; j < g.rows; ++j)
    for (int i = 0; i < g.cols; ++i) pts.push_back(pose.origin + pose.r * Vec3(i * s, j * s, 0.0));
  return pts;
}

nlohmann::json boardTruth(const Rig& rig, const Scene& scene, int object, const BoardGeometry& g,
                          const BoardPose& pose) {
  nlohmann::json t;
  t["type"] = "planar_checkerboard";
  t["square_mm"] = g.square_mm;
  t["inner_corners"] = {g.cols, g.rows};
  t["squares"] = {g.cols + 1, g.rows + 1};
  t["margin_mm"] = g.margin_mm;
  t["object_id"] = object + 1;
  t["pose"] = {
      {"R", matJson(pose.r)},
      {"t", vecJson(pose.origin)},
      {"meaning",
       "X_cam = R.(i*square, j*square, 0) + t for inner corner (i, j); the top-left square is black"}};
  const Vec3 n = pose.r.col(2);
  t["plane"] = {{"n", vecJson(n)},
                {"d", n.dot(pose.origin)},
                {"meaning", "n.X = d, n = board z (away from the camera)"}};
  const auto pts = boardCorners(g, pose);
  nlohmann::json c3 = nlohmann::json::array();
  for (const auto& p : pts) c3.push_back(vecJson(p));
  t["corners_3d"] = c3;
  t["corners_in_views"] = projectPointsAllViews(rig, scene, object, pts);
  return t;
}

bool boardBeyondTube(const RigConfig& c, const Rig& rig, const BoardGeometry& g, const BoardPose& pose) {
  if (!c.tube.present) return pose.origin.z() > 20;
  const double x0 = -g.square_mm - g.margin_mm, x1 = g.cols * g.square_mm + g.margin_mm;
  const double y0 = -g.square_mm - g.margin_mm, y1 = g.rows * g.square_mm + g.margin_mm;
  for (double x : {x0, x1})
    for (double y : {y0, y1})
      if (rig.tube().farPlane().signedDistance(pose.origin + pose.r * Vec3(x, y, 0)) < 1.0) return false;
  return true;
}

BoardPose flatPose(const ParamSet& p, double zt, double dz, const BoardGeometry& g, bool has_offsets) {
  const double rx = p.number("tilt_x_deg") * kDeg, ry = p.number("tilt_y_deg") * kDeg;
  const double rz = p.has("roll_deg") ? p.number("roll_deg") * kDeg : 0.0;
  const Mat3 r = rotXYZ(rx, ry, rz);
  Vec3 centre(0, 0, zt + dz);
  if (has_offsets) centre += Vec3(p.number("offset_x_mm"), p.number("offset_y_mm"), 0.0);
  const double s = g.square_mm;
  return {r, centre - r * Vec3((g.cols - 1) * s / 2, (g.rows - 1) * s / 2, 0.0)};
}

}  // namespace mvhsi::sim
