// SPDX-License-Identifier: Apache-2.0
// The ring light of the rig (paper Fig. 8: "a light ring") and its images in the mirror tube.
//
// The ring (radius ρ, centred on the optical axis, in the plane z = z_ring just in front of the tube's
// near end, emitting forward with a cosⁿ profile) reaches a point P beyond the far end directly and via
// up to two mirror reflections (1 + 4 + 12 light paths). Each path is the straight segment from P to the
// path's virtual source (the ring reflected in the mirrors), valid where it passes through the far
// aperture, hits the mirrors inside their rectangles and enters through the near aperture. The ring's
// finite size softens the tube-rim shadows: at the limiting edge of each path, the visible fraction of the
// ring is ½ + asin(δ/ρ_eff)/π (exact for a thin ring and one straight edge), δ the distance of the line of
// sight from the edge and ρ_eff the ring radius projected there. Shadows cast by scene objects use four
// points of the ring. Mirror reflectivity R multiplies each bounce.
#pragma once

#include <vector>

#include "sim/mirror_tube.h"
#include "sim/scene.h"

namespace mvhsi::sim {

struct RingLightConfig {
  double radius_mm = 30.0;
  double z_mm = 39.3;          // camera frame; default: 1 mm in front of the tube's near end
  double emission_power = 2.0; // cosⁿ angular profile about +z
  bool shadows = true;         // object shadows (4 ring samples)
};

struct Irradiance {
  double diffuse = 0.0;   // irradiance (relative units) on a surface with normal N
  double specular = 0.0;  // specular radiance factor: reflected radiance = specular (same units as E/π)
};

class LightModel {
 public:
  LightModel(const MirrorTube& tube, const RingLightConfig& config);

  // Irradiance at P (normal N facing the light side, unit) and specular radiance toward `to_viewer` (unit,
  // from P toward the camera along the arriving ray). `scene` (may be null) casts shadows.
  Irradiance evaluate(const Vec3& p, const Vec3& n, const Vec3& to_viewer, const Scene* scene,
                      const Material* material) const;

  // Irradiance on the reference white: P on the axis at distance z_ref, facing the camera, no shadows.
  double referenceIrradiance(double z_ref_mm) const;

  int pathCount() const { return int(paths_.size()); }

 private:
  struct Path {
    int bounces = 0;
    int8_t mirror[2] = {0, 0};  // from the light: mirror[0] hit first
    Vec3 source;                // virtual ring centre (unfolded into P's space)
    Vec3 axis;                  // virtual ring axis (emission direction)
    Vec3 samples[4];            // virtual positions of four ring points (shadows, specular)
    double attenuation = 1.0;   // R^bounces
  };
  // Visible fraction of the ring along path `k` from P (0 if blocked), and the far-aperture crossing
  // parameter (fraction of the way from P to the source where the path leaves the tube region).
  double visibility(const Path& path, const Vec3& p, double* s_exit) const;

  const MirrorTube& tube_;
  RingLightConfig config_;
  std::vector<Path> paths_;
};

}  // namespace mvhsi::sim
