// SPDX-License-Identifier: Apache-2.0
#include "sim/rig.h"

#include <Eigen/LU>
#include <cmath>

#include "sim/frames.h"

namespace mvhsi::sim {

namespace {

Mat3 kMatrix(const CameraModel& c) {
  Mat3 k;
  k << c.fx, c.skew, c.cx, 0, c.fy, c.cy, 0, 0, 1;
  return k;
}
nlohmann::json cameraJson(const CameraModel& c, double pitch_mm) {
  return {{"width", c.width},
          {"height", c.height},
          {"fx", c.fx},
          {"fy", c.fy},
          {"cx", c.cx},
          {"cy", c.cy},
          {"skew", c.skew},
          {"K", matJson(kMatrix(c))},
          {"dist", {c.dist.k1, c.dist.k2, c.dist.p1, c.dist.p2, c.dist.k3}},
          {"dist_order", "k1,k2,p1,p2,k3 (OpenCV distCoeffs order)"},
          {"pixel_pitch_mm", pitch_mm},
          {"focal_length_mm", c.fx * pitch_mm}};
}
const Vec3 kNominal[4] = {Vec3(-1, 0, 0), Vec3(1, 0, 0), Vec3(0, -1, 0), Vec3(0, 1, 0)};

}  // namespace

Rig::Rig(const RigConfig& config) : config_(config) {
  tube_ = std::make_unique<MirrorTube>(config.tube);
  light_ = std::make_unique<LightModel>(*tube_, config.light);
  reference_irradiance_ = light_->referenceIrradiance(config.reference_distance_mm);
  if (!(reference_irradiance_ > 0)) reference_irradiance_ = 1.0;
}

nlohmann::json rigTruthJson(const Rig& rig) {
  const RigConfig& cfg = rig.config();
  const MirrorTube& tube = rig.tube();
  nlohmann::json j;
  j["conventions"] = {
      {"frame",
       "real DSLR camera frame (OpenCV): x right, y down, z forward; origin at the projection centre"},
      {"units", "millimetres, pixels, radians unless the key says _mrad"},
      {"pixel_origin", "(0,0) is the centre of the top-left pixel"},
      {"plane",
       "{X : n.X = d}; mirror normals point away from the tube axis, d > 0 is the distance from "
       "the camera centre; reflective side faces the axis"},
      {"view_transform",
       "a point X seen through a view appears where the real camera sees M.X + t "
       "(pixel = project(K, dist, M.X + t)); M is a product of reflections"},
      {"flipped_view",
       "R = F.M, t = F.t with F = diag(-1,1,1) (left/right views flipped horizontally), "
       "diag(1,-1,1) (top/bottom flipped vertically) or diag(-1,-1,1) (corner views, 180 deg): "
       "the proper pose X_virtual = R.X_real + t of the flipped virtual camera, as "
       "stereoCalibrate(real, flipped view) returns it; its intrinsics are flipped_camera"}};
  j["dslr"] = cameraJson(cfg.dslr.camera, cfg.dslr.pixel_pitch_mm);
  j["dslr"]["focus_distance_mm"] = cfg.dslr.focus_distance_mm;
  const TubeConfig& t = cfg.tube;
  j["tube"] = {{"present", t.present},
               {"inner_mm", t.inner_mm},
               {"length_mm", t.length_mm},
               {"camera_to_tube_mm", t.camera_to_tube_mm},
               {"reflectivity", t.reflectivity},
               {"axis_point", vecJson(tube.axisPoint())},
               {"axis_dir", vecJson(tube.axisDir())},
               {"near_plane", {{"n", vecJson(tube.nearPlane().n)}, {"d", tube.nearPlane().d}}},
               {"far_plane", {{"n", vecJson(tube.farPlane().n)}, {"d", tube.farPlane().d}}},
               {"misalignment",
                {{"offset_x_mm", t.offset_x_mm},
                 {"offset_y_mm", t.offset_y_mm},
                 {"tilt_x_mrad", t.tilt_x_mrad},
                 {"tilt_y_mrad", t.tilt_y_mrad},
                 {"roll_mrad", t.roll_mrad}}}};
  j["target_distance_mm"] = cfg.target_distance_mm;
  j["max_bounces"] = cfg.max_bounces;
  j["ring_light"] = {{"radius_mm", cfg.light.radius_mm},
                     {"width_mm", cfg.light.width_mm},
                     {"z_mm", cfg.light.z_mm},
                     {"emission_power", cfg.light.emission_power}};
  const char* names[4] = {"left", "right", "top", "bottom"};
  nlohmann::json mirrors = nlohmann::json::array();
  if (tube.present()) {
    for (int m = 0; m < 4; ++m) {
      const Plane& p = tube.mirror(m);
      const Vec3& n0 = kNominal[m];
      const Vec3 side = Vec3::UnitZ().cross(n0);  // in the section plane, perpendicular to n0
      mirrors.push_back({{"index", m},
                         {"name", names[m]},
                         {"normal", vecJson(p.n)},
                         {"distance_mm", p.d},
                         {"tilt_total_mrad", 1e3 * std::acos(std::min(1.0, p.n.dot(n0)))},
                         {"tilt_about_z_mrad", 1e3 * std::atan2(p.n.dot(side), p.n.dot(n0))},
                         {"tilt_toward_z_mrad", 1e3 * std::asin(p.n.z())},
                         {"configured_error",
                          {{"twist_mrad", t.mirrors[size_t(m)].twist_mrad},
                           {"pitch_mrad", t.mirrors[size_t(m)].pitch_mrad},
                           {"offset_mm", t.mirrors[size_t(m)].offset_mm}}}});
    }
  }
  j["mirrors"] = mirrors;
  nlohmann::json views = nlohmann::json::array();
  const int max_view = tube.present() ? (cfg.max_bounces >= 2 ? 21 : 5) : 1;
  const CameraModel& cam = cfg.dslr.camera;
  for (int id = 0; id < max_view; ++id) {
    int8_t ms[2];
    int count = 0;
    if (!viewMirrors(id, ms, &count)) continue;
    Mat3 m;
    Vec3 tt;
    tube.viewTransform(ms, count, &m, &tt);
    nlohmann::json v = {{"id", id}, {"name", viewName(id)}, {"bounces", count}};
    nlohmann::json seq = nlohmann::json::array();
    for (int i = 0; i < count; ++i) seq.push_back(names[ms[i]]);
    v["mirrors"] = seq;
    v["M"] = matJson(m);
    v["t"] = vecJson(tt);
    v["det"] = m.determinant();
    const Vec3 centre = -m.transpose() * tt;
    v["centre_mm"] = vecJson(centre);
    v["baseline_mm"] = centre.norm();
    if (count > 0) {
      // Flip: horizontal for an odd number of x-mirrors, vertical for an odd number of y-mirrors.
      bool fx = false, fy = false;
      for (int i = 0; i < count; ++i) (ms[i] <= kRight ? fx : fy) = !(ms[i] <= kRight ? fx : fy);
      Mat3 f = Mat3::Identity();
      if (fx) f(0, 0) = -1;
      if (fy) f(1, 1) = -1;
      CameraModel fc = cam;
      if (fx) {
        fc.cx = cam.width - 1 - cam.cx;
        fc.dist.p2 = -cam.dist.p2;
        fc.skew = -cam.skew;
      }
      if (fy) {
        fc.cy = cam.height - 1 - cam.cy;
        fc.dist.p1 = -cam.dist.p1;
        fc.skew = -fc.skew;
      }
      // Opposite-pair views (two x-mirrors or two y-mirrors: 6, 9, 16, 19) reflect twice about the same axis,
      // so F = I and they are not flipped: "none", like the centre view.
      v["image_flip"] = fx && fy ? "both" : fx ? "horizontal" : fy ? "vertical" : "none";
      v["flipped"] = {{"R", matJson(f * m)}, {"t", vecJson(f * tt)}, {"det", (f * m).determinant()}};
      v["flipped_camera"] = cameraJson(fc, cfg.dslr.pixel_pitch_mm);
    } else {
      v["image_flip"] = "none";
    }
    views.push_back(v);
  }
  j["views"] = views;
  const CcdConfig& c = cfg.ccd;
  const Mat3 r = c.rotation;
  const Vec3 tc = -r * c.centre_mm;
  j["ccd"] = cameraJson(c.camera, c.pixel_pitch_mm);
  j["ccd"]["pose"] = {{"R", matJson(r)},
                      {"t", vecJson(tc)},
                      {"centre_mm", vecJson(c.centre_mm)},
                      {"meaning", "X_ccd = R.X_dslr + t"}};
  // Homography of the target plane z = target_distance (DSLR frame): undistorted CCD pixel → undistorted
  // DSLR pixel, H = K_dslr · Rᵀ(I − t n_cᵀ/d_c) · K_ccd⁻¹ with n_c = R·z, d_c = z_t + n_c·t.
  const Vec3 nc = r * Vec3::UnitZ();
  const double dc = cfg.target_distance_mm + nc.dot(tc);
  const Mat3 hn = r.transpose() * (Mat3::Identity() - tc * nc.transpose() / dc);
  Mat3 h = kMatrix(cfg.dslr.camera) * hn * kMatrix(c.camera).inverse();
  h /= h(2, 2);
  j["ccd"]["homography_to_dslr_at_target_plane"] = matJson(h);
  j["ccd"]["f_number"] = c.f_number;
  return j;
}

}  // namespace mvhsi::sim
