// SPDX-License-Identifier: Apache-2.0
// One camera ray through the rig: mirror tube, then the scene.
#pragma once

#include <cstdint>

#include "sim/rig.h"
#include "sim/scene.h"

namespace mvhsi::sim {

struct Sample {
  uint8_t view = kNoView;  // view id (sim/mirror_tube.h), kNoView when the ray reached nothing
  int object = -1;         // scene object index, −1 when nothing was hit
  int bounces = 0;
  Hit hit;
  Vec3 dir = Vec3::UnitZ();  // ray direction arriving at the hit
  double path_factor = 0.0;  // mirror reflectivity^bounces
  double unfolded_z = 0.0;   // axial coordinate of the unfolded hit (= object distance for focusing)
  bool valid() const { return object >= 0; }
};

class Tracer {
 public:
  Tracer(const Rig& rig, const Scene& scene) : rig_(rig), scene_(scene) {}
  // origin and unit dir in the DSLR frame; dir0_z is the z component of the initial direction in the
  // camera's own frame (for the unfolded axial distance).
  Sample trace(const Vec3& origin, const Vec3& dir, double dir0_z) const {
    Sample s;
    const TubePath path = rig_.tube().trace(origin, dir, rig_.config().max_bounces);
    if (!path.exited) return s;
    Hit h;
    if (!scene_.intersect(path.point, path.dir, 1e-9, 1e9, &h)) return s;
    s.view = viewIdOf(path);
    s.object = h.object;
    s.bounces = path.bounces;
    s.hit = h;
    s.dir = path.dir;
    s.path_factor = 1.0;  // reflectivity^bounces (a loop: std::pow would be ~2 % of a render)
    for (int b = 0; b < path.bounces; ++b) s.path_factor *= rig_.config().tube.reflectivity;
    s.unfolded_z = dir0_z * (path.length + h.t);
    return s;
  }
  const Scene& scene() const { return scene_; }
  const Rig& rig() const { return rig_; }

 private:
  const Rig& rig_;
  const Scene& scene_;
};

}  // namespace mvhsi::sim
