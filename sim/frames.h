// SPDX-License-Identifier: Apache-2.0
// Rotations as the scene files give them and the JSON form of vectors and matrices in the ground truth, for
// the rig and the scene builders.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "sim/camera_model.h"

namespace mvhsi::sim {

inline constexpr double kDeg = M_PI / 180.0;

// R = Rz(rz)·Ry(ry)·Rx(rx), angles in radians.
inline Mat3 rotXYZ(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rz, Vec3::UnitZ()) * Eigen::AngleAxisd(ry, Vec3::UnitY()) *
          Eigen::AngleAxisd(rx, Vec3::UnitX()))
      .toRotationMatrix();
}

inline nlohmann::json vecJson(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

// Row by row.
inline nlohmann::json matJson(const Mat3& m) {
  nlohmann::json j = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) j.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return j;
}

}  // namespace mvhsi::sim
