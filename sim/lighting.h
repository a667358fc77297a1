// SPDX-License-Identifier: Apache-2.0
// The ring light of the rig (paper Fig. 8: "a light ring") and its images in the mirror tube.
//
// The ring (radius ρ, centred on the optical axis, in the plane z = z_ring just in front of the tube's
// near end, emitting forward with a cosⁿ profile) reaches a point P beyond the far end directly and via
// up to two mirror reflections (1 + 4 + 12 light paths). Each path is the straight segment from P to the
// path's virtual source (the ring reflected in the mirrors), valid where it passes through the far
// aperture, hits the mirrors inside their rectangles and enters through the near aperture. The ring's
// finite size softens the tube-rim shadows: at the limiting edge of each path, the visible fraction of the
// emitting annulus (radii ρ1..ρ2) is that of disc ρ2 minus disc ρ1, a disc's being ½ + (v√(1−v²) + asin v)/π
// with v = δ/ρ_eff (exact for one straight edge), δ the distance of the line of sight from the edge and
// ρ_eff the radius projected there. Shadows cast by scene objects use four
// points of the ring. Mirror reflectivity R multiplies each bounce. The two orders of a reflection pair in
// a corner of the tube are one path (they share one virtual source), so 1 + 4 + 4 + 4 paths in all.
#pragma once

#include <vector>

#include "sim/mirror_tube.h"
#include "sim/scene.h"

namespace mvhsi::sim {

struct RingLightConfig {
  double radius_mm = 28.0;      // mean radius of the LED annulus
  double width_mm = 8.0;        // radial width of the annulus
  double z_mm = 39.3;           // camera frame; default: 1 mm in front of the tube's near end
  double emission_power = 2.0;  // cosⁿ angular profile about +z
  bool shadows = true;          // object shadows (4 ring samples)
};

struct Irradiance {
  double diffuse = 0.0;   // irradiance (relative units) on a surface with normal N
  double specular = 0.0;  // specular radiance factor: reflected radiance = specular (same units as E/π)
};

// Which light paths reach a point, and how: bit k of `full` is set when path k arrives unclipped by the
// tube's edges and unshadowed; of `partial` when it is clipped (penumbra of a tube edge) or partly
// shadowed. Where two points have equal `full` sets and no partial path, the irradiance between them is a
// sum of smooth terms (cosines over squared distances): interpolation there is safe (LightGrid).
struct PathSet {
  uint32_t full = 0;
  uint32_t partial = 0;
  bool smoothWith(const PathSet& o) const { return partial == 0 && o.partial == 0 && full == o.full; }
};

class LightModel {
 public:
  LightModel(const MirrorTube& tube, const RingLightConfig& config);

  // Irradiance at P (normal N facing the light side, unit) and specular radiance toward `to_viewer` (unit,
  // from P toward the camera along the arriving ray). `scene` (may be null) casts shadows. `hull_object`:
  // the object P lies on when P is on a supporting plane of it with outward normal N (Hit::on_hull), else
  // −1; shadow rays leaving that plane then skip the object (same result, fewer tests).
  Irradiance evaluate(const Vec3& p, const Vec3& n, const Vec3& to_viewer, const Scene* scene,
                      const Material* material, PathSet* paths = nullptr, int hull_object = -1) const;

  // The same split in two, for interpolation across surfaces whose normal varies (LightGrid):
  // pathWeights() is the part of each path's contribution that depends on the position only —
  // R^bounces · visible ring fraction · emission / r² · unshadowed fraction of the ring — and
  // fromWeights() adds the cosine (and specular) terms of a given normal. fromWeights(p, n,
  // pathWeights(p, n)) equals evaluate(p, n) to float rounding. Paths that N faces away from get NaN
  // ("not known here"): their shadow rays from P would mostly test P's own surface, which says nothing
  // about a neighbour whose normal faces the path.
  static constexpr int kMaxPaths = 17;
  // pathWeights also fills `paths` (if given) like evaluate. fromWeights returns false when a path whose
  // weight is NaN faces N (its shadows were not traced for this normal): evaluate exactly instead.
  void pathWeights(const Vec3& p, const Vec3& n, const Scene* scene, float* w, PathSet* paths = nullptr,
                   int hull_object = -1) const;
  bool fromWeights(const Vec3& p, const Vec3& n, const Vec3& to_viewer, const float* w,
                   const Material* material, Irradiance* out) const;

  // Irradiance on the reference white: P on the axis at distance z_ref, facing the camera, no shadows.
  double referenceIrradiance(double z_ref_mm) const;

  int pathCount() const { return int(paths_.size()); }
  // Visible ring fraction of every light path at P (direct, 4 single, 4 merged corner pairs, 4 ordered
  // opposite pairs: 13), for inspection and tests.
  std::vector<double> pathVisibilities(const Vec3& p) const {
    std::vector<double> v;
    double s;
    for (const Path& path : paths_) v.push_back(visibility(path, p, &s));
    return v;
  }

 private:
  struct Path {
    int bounces = 0;
    int8_t mirror[2] = {0, 0};  // from the light: mirror[0] hit first
    // Adjacent mirrors (a corner): both orders of the two reflections lead to (nearly) the same virtual
    // source and the line of sight meets the shared corner line, so they are one path (visibilityCorner).
    bool corner = false;
    Vec3 source;               // virtual ring centre (unfolded into P's space)
    Vec3 axis;                 // virtual ring axis (emission direction)
    Vec3 samples[4];           // virtual positions of four ring points (shadows, specular)
    double attenuation = 1.0;  // R^bounces
    // Corner paths: the corner line (unit direction, a point on it) and its axial edge frame.
    Vec3 corner_e = Vec3::Zero(), corner_c0 = Vec3::Zero(), corner_u_ax = Vec3::Zero(),
         corner_e_ax = Vec3::Zero();
  };
  // An edge of the tube's apertures or mirrors: its direction e and the in-plane direction u pointing
  // inward. They depend on the tube only, so they are computed once here rather than for every
  // visibility query (where they would be most of its cost).
  struct EdgeFrame {
    Vec3 e, u;
  };
  // Visible fraction of the ring along path `k` from P (0 if blocked), and the far-aperture crossing
  // parameter (fraction of the way from P to the source where the path leaves the tube region).
  double visibility(const Path& path, const Vec3& p, double* s_exit) const;
  double annulusFraction(double v) const;
  double emission(double cos_e) const;  // cosⁿ profile of the ring about its axis
  // How many of the path's four ring samples P sees past the scene's objects (from just above the surface).
  int openRingSamples(const Path& path, const Vec3& p, const Vec3& n, double s_exit, const Scene& scene,
                      int hull_object) const;
  double visibilityCorner(const Path& path, const Vec3& p, double* s_exit) const;
  double visibilityOrdered(const Vec3& source, const int8_t* mirrors, int bounces, int skip_corner_with,
                           const Vec3& p, double* s_exit) const;

  const MirrorTube& tube_;
  RingLightConfig config_;
  std::vector<Path> paths_;
  EdgeFrame section_[4];     // sides of the end apertures (normal a): e = a × n_k, u = −(n_k ⟂ a)
  EdgeFrame axial_[4];       // near/far edges of mirror m: e = n_m × a, u = a ⟂ n_m (far edge: −u)
  EdgeFrame lateral_[4][4];  // corner line of mirror m with mirror j: e = n_m × n_j, u = −(n_j ⟂ n_m)
};

}  // namespace mvhsi::sim
