// SPDX-License-Identifier: Apache-2.0
// `board_cylinder`: a checkerboard printed on a cylinder (a round fixture), the curved-surface test of
// reconstruction; its corners' truth follows the arc length on the cylinder.
#include <cmath>

#include "sim/scene_builders/boards.h"

namespace mvhsi::sim {

Status buildBoardCylinder(BuildContext& b) {
  const ParamSet& p = b.p;
  const double radius = 0.5 * p.number("diameter_mm"), s = p.number("square_mm");
  const int cols = p.integer("cols"), rows = p.integer("rows");
  const double zt = b.rc.target_distance_mm + p.number("offset_z_mm");
  const double ang = p.number("axis_angle_deg") * kDeg, tilt = p.number("axis_tilt_deg") * kDeg;
  const Vec3 axis =
      Vec3(std::cos(ang) * std::cos(tilt), std::sin(ang) * std::cos(tilt), std::sin(tilt)).normalized();
  // Apex line (nearest to the camera) through (0, 0, zt): the axis lies one radius behind it.
  const Vec3 toward_camera = (Vec3(0, 0, -1) - Vec3(0, 0, -1).dot(axis) * axis).normalized();
  const Vec3 centre = Vec3(0, 0, zt) - radius * toward_camera;
  const double half_len = 0.5 * p.number("length_mm");
  auto shape = std::make_unique<CylinderShape>(centre, axis, toward_camera, radius, -half_len, half_len);
  // Check it clears the tube.
  for (double sa : {-half_len, half_len})
    for (double ph = -M_PI / 2; ph <= M_PI / 2; ph += M_PI / 16) {
      const Vec3 bvec = axis.cross(toward_camera);
      const Vec3 q = centre + sa * axis + radius * (std::cos(ph) * toward_camera + std::sin(ph) * bvec);
      if (b.rc.tube.present && b.rig.tube().farPlane().signedDistance(q) < 1.0) {
        return absl::InvalidArgumentError(
            fmt::format("{}: the cylinder reaches into the mirror tube", b.out->name));
      }
    }
  auto scene = std::make_shared<Scene>();
  Material m = boardMaterial(p, s, cols, rows, paperGrain(uint64_t(p.integer("seed")) + 404), Vec2(2.2, 9.1));
  // uv = (radius·φ from the apex line, axial s); the inner-corner grid is centred on the apex.
  m.checker.origin = Vec2(-(cols - 1) * s / 2, -(rows - 1) * s / 2);
  const int mi = scene->addMaterial(m);
  const int obj = scene->addObject("cylinder_checkerboard", std::move(shape), mi);
  addBackground(scene.get(), b.rc.target_distance_mm + p.number("background_z_mm"), 2000, 0.03,
                "black_cloth");
  const Vec3 bvec = axis.cross(toward_camera);
  std::vector<Vec3> pts;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i) {
      const double u = m.checker.origin.x() + i * s, v = m.checker.origin.y() + j * s;
      const double ph = u / radius;
      pts.push_back(centre + v * axis + radius * (std::cos(ph) * toward_camera + std::sin(ph) * bvec));
    }
  nlohmann::json t;
  t["type"] = "cylindrical_checkerboard";
  t["diameter_mm"] = 2 * radius;
  t["axis_point"] = vecJson(centre);
  t["axis_dir"] = vecJson(axis);
  t["apex_dir"] = vecJson(toward_camera);
  t["square_mm"] = s;
  t["inner_corners"] = {cols, rows};
  t["object_id"] = obj + 1;
  t["corner_layout"] =
      "corner (i,j) at arc length (i-(cols-1)/2)*square from the apex line, axial (j-(rows-1)/2)*square";
  nlohmann::json c3 = nlohmann::json::array();
  for (const auto& q : pts) c3.push_back(vecJson(q));
  t["corners_3d"] = c3;
  t["corners_in_views"] = projectPointsAllViews(b.rig, *scene, obj, pts);
  b.out->shots.push_back({"shot", scene, t});
  b.out->spectral = false;
  return OkStatus();
}

}  // namespace mvhsi::sim
