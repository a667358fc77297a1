// SPDX-License-Identifier: Apache-2.0
// Scene description of the simulated rig: exact analytic shapes (rectangles, cylinders, capsules, a
// height field with a crater), their materials (matte paper with a checkerboard and paper grain,
// Spectralon, tissue with per-point StO2/tHb/scattering) and ray intersection. All positions are in the
// real DSLR's camera frame (x right, y down, z forward, mm).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "sim/camera_model.h"
#include "sim/texture.h"

namespace mvhsi::sim {

struct Hit {
  double t = std::numeric_limits<double>::infinity();  // along the ray from its origin, mm
  Vec3 p = Vec3::Zero();                               // point
  Vec3 n = Vec3::UnitZ();                              // unit normal, facing the incoming ray
  Vec2 uv = Vec2::Zero();                              // surface coordinates, mm (texture space)
  int object = -1;                                     // index in Scene::objects()
  bool back = false;  // met the back face (n flipped to face the ray): another surface than the front
  // p lies on a supporting plane of its object's solid, with n its outward normal: a ray leaving p with
  // d·n > 0 cannot meet the object again (shadow rays from there skip it; Scene::occluded).
  bool on_hull = false;
  // Which smooth piece of its object's surface p lies on (shapes with creases number them: the wound's dome,
  // crater and cut wall). Hits on one patch can be interpolated between (Shape::surfaceAt); across a crease
  // they cannot.
  uint8_t patch = 0;
};

struct Aabb {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
  void add(const Vec3& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // Slab test: does the ray (origin o, 1/d) meet the box within [0, tmax]? Always true from inside.
  bool hit(const Vec3& o, const Vec3& inv_d, double tmax) const;
  bool contains(const Vec3& p) const {
    return p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y() && p.z() >= lo.z() &&
           p.z() <= hi.z();
  }
};

class Shape {
 public:
  virtual ~Shape() = default;
  // Nearest intersection with t in (t_min, t_max); fills t, p, n (facing the ray), uv.
  virtual bool intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const = 0;
  virtual Aabb bounds() const = 0;
  // True when intersect() rejects a ray that misses as fast as the slab test of bounds() would: the scene
  // then calls it directly (the box test would be ~3 % of a wound shot, spent on rays that hit it anyway).
  virtual bool rejectsAsFastAsItsBox() const { return false; }
  // The point of the surface's smooth piece `patch` nearest to q along the shape's own projection direction
  // (q is an interpolation of hits on that patch, off the surface by far less than the patch's radius of
  // curvature): fills p, n (facing d), uv, back, on_hull and patch, not t. False when the shape offers no
  // such projection or q is not over that patch: the renderer then traces the pixel's ray.
  virtual bool surfaceAt(const Vec3& q, const Vec3& d, uint8_t patch, Hit* hit) const {
    (void)q, (void)d, (void)patch, (void)hit;
    return false;
  }
  // False when surfaceAt() never projects: the renderer then builds no q for it (on every odd pixel of a
  // cylinder that would be ~2 % of a shot).
  virtual bool hasSurfaceAt() const { return false; }
};

// Planar rectangle. Local frame: X = R·(x, y, 0) + origin; uv = (x, y) in [x0,x1]×[y0,y1].
// For a checkerboard the local frame is OpenCV's board frame: origin at the first inner corner, x along
// the columns, y along the rows, z = R.col(2) pointing into the board (away from the camera).
class RectShape : public Shape {
 public:
  RectShape(const Mat3& r, const Vec3& origin, double x0, double x1, double y0, double y1);
  bool intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const override;
  Aabb bounds() const override;
  bool rejectsAsFastAsItsBox() const override { return true; }  // one plane, then its rectangle
  const Mat3& rotation() const { return r_; }
  const Vec3& origin() const { return origin_; }

 private:
  Mat3 r_;
  Vec3 origin_;
  double x0_, x1_, y0_, y1_;
};

// Finite cylinder (outer surface; the inner surface is hit only through the open ends).
// uv = (radius·φ, s): φ measured from `ref` toward axis × ref, s along the axis from `centre`, s ∈ [s0, s1].
class CylinderShape : public Shape {
 public:
  CylinderShape(const Vec3& centre, const Vec3& axis, const Vec3& ref, double radius, double s0, double s1);
  bool intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const override;
  Aabb bounds() const override;
  double radius() const { return r_; }
  const Vec3& centre() const { return c_; }
  const Vec3& axis() const { return a_; }

 private:
  Vec3 c_, a_, ref_, b_;
  double r_, s0_, s1_;
};

// Capsule: the points within `radius` of the segment A→B (fingers, the phantom tube's rounded end).
// uv = (radius·φ around the axis from `ref`, s = position along the axis from A, −r..L+r on the caps).
class CapsuleShape : public Shape {
 public:
  CapsuleShape(const Vec3& a, const Vec3& b, const Vec3& ref, double radius);
  bool intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const override;
  Aabb bounds() const override;

 private:
  Vec3 a_, b_, axis_, ref_, bref_;
  double len_, r_;
};

// Smooth convex dome (ellipsoid cap) with an elliptical crater: a foot/heel-like surface with a wound.
// Local frame X = R·x + origin, local z points into the object (away from the camera):
//   z(x,y) = az·(1 − sqrt(1 − (x/ax)² − (y/ay)²)) + w(x,y),  (x/ax)²+(y/ay)² ≤ rho_max²
//   w = depth·(1 − ρ^exponent) for ρ < 1,  ρ² = (u/wa)² + (v/wb)², (u,v) = crater coordinates rotated by
//   crater_angle about (cx, cy). Depth is measured along local z below the intact dome.
struct WoundGeometry {
  double ax = 60, ay = 40, az = 45, rho_max = 0.9;
  double cx = 0, cy = 0, wa = 9, wb = 6, angle_rad = 0.3, depth = 3, exponent = 4;
};
class WoundSurfaceShape : public Shape {
 public:
  WoundSurfaceShape(const Mat3& r, const Vec3& origin, const WoundGeometry& g);
  bool intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const override;
  Aabb bounds() const override;
  bool rejectsAsFastAsItsBox() const override { return true; }  // the enclosing ellipsoid's quadratic first
  // Patches: the intact dome, the crater (inside its rim) and the cut wall (no projection: false). q is
  // projected along the local z axis onto the height field.
  static constexpr uint8_t kDome = 0, kCrater = 1, kWall = 2;
  bool surfaceAt(const Vec3& q, const Vec3& d, uint8_t patch, Hit* hit) const override;
  bool hasSurfaceAt() const override { return true; }
  // Height and gradient in the local frame; crater part separately (for truth).
  double height(double x, double y, double* zx = nullptr, double* zy = nullptr) const;
  double crater(double x, double y, double* wx = nullptr, double* wy = nullptr) const;
  double dome(double x, double y, double* zx = nullptr, double* zy = nullptr) const;
  const WoundGeometry& geometry() const { return g_; }
  const Mat3& rotation() const { return r_; }
  const Vec3& origin() const { return origin_; }

 private:
  bool domainInterval(const Vec3& ol, const Vec3& dl, const Vec3& oo, const Vec3& dd, double t_min,
                      double t_max, double* s_in, double* s0, double* s1) const;
  bool craterRoot(const Vec3& ol, const Vec3& dl, double s_start, double s_end, double* root) const;
  Mat3 r_;
  Vec3 origin_;
  WoundGeometry g_;
  Vec3 inv_axes_;  // 1/ax, 1/ay, 1/az
  double zmax_, grad_max_crater_;
  // Bound on the concavity of the crater term inside its footprint, −∂²w/∂e² ≤ crater_concavity_ for every
  // unit direction e in (x, y); < 0 when the exponent is below 2 (w not twice differentiable at the centre).
  double crater_concavity_;
  double ca_, sa_;  // cos/sin of the crater angle
};

// --- Materials ---------------------------------------------------------------------------------------

// Checkerboard printed on the surface in uv (mm): squares_x × squares_y squares of side square_mm; uv (0,0)
// is the first inner corner, square (i, j) spans u ∈ [(i−1)s, i·s], v ∈ [(j−1)s, j·s]; (i+j) even is
// black (the top-left square is black). Outside the squares is the white margin.
struct Checker {
  double square_mm = 0.0;  // 0: no checkerboard
  int squares_x = 0, squares_y = 0;
  double black = 0.05, white = 0.80;  // diffuse reflectance of toner and paper
  Vec2 origin = Vec2::Zero();         // surface uv of the first inner corner
  double at(const Vec2& uv) const;    // uv in surface coordinates (origin subtracted here)
  bool enabled() const { return square_mm > 0; }
};

// Flat: spectrally flat diffuse reflectance (paper, cloth). Spectralon: the white reference curve.
// Tissue: diffusion-theory haemoglobin tissue. HbFilm: a thin haemoglobin film (cuvette) on a white
// diffuser, R(λ) = albedo·10^(−ε_mix(λ)·cL) (double pass folded into cL): exactly Beer–Lambert.
enum class SpectralKind { Flat, Spectralon, Tissue, HbFilm };

// Two-layer skin/tissue optics (sim/spectral_model.h): diffusion-theory dermis reflectance with a µs′
// power law, optionally under a melanin epidermis.
// Forward model of the dermis' total diffuse reflectance (rig parameter `tissue.model`, default monte-carlo).
//   MonteCarlo: white photon Monte Carlo, g = 0.9, Fresnel boundary (sim/tissue_mc.h): radiative transport,
//               independent of the oximetry's calibration (δ-P1); tables for n = 1.33 and 1.40 only.
//   Diffusion:  Farrell, Patterson & Wilson 1992: any n, but 34 % high where µa/µs′ = 0.2. The struct's
//   default,
//               because it is valid for every refractive index; the scene builders follow the rig parameter.
enum class ReflectanceModel { Diffusion, MonteCarlo };

struct TissueOptics {
  ReflectanceModel reflectance = ReflectanceModel::Diffusion;
  double mus_prime_500_per_cm = 46.0;  // reduced scattering at 500 nm (Jacques 2013, skin)
  double mus_power = 1.421;            // µs′(λ) = µs′500 · (λ/500 nm)^−b
  double melanin_fraction = 0.0;       // epidermal melanosome volume fraction (0 = no epidermis)
  double epidermis_mm = 0.06;
  double refractive_index = 1.4;
  bool bloodless_baseline = true;  // add Jacques' bloodless-dermis background absorption
};

struct TissueState {
  double sto2 = 0.7;     // 0..1
  double thb_uM = 40.0;  // total haemoglobin in tissue, µmol/L of Hb tetramer (Prahl's molar basis)
  double scatter = 1.0;  // multiplier on µs′
};
using TissueField = std::function<TissueState(const Vec3& p, const Vec2& uv, double time_s)>;

struct Material {
  std::string name;
  SpectralKind kind = SpectralKind::Flat;
  double albedo = 0.8;  // Flat: spectrally flat diffuse reflectance (without checker)
  Checker checker;
  std::shared_ptr<const NoiseTexture> grain;  // paper grain / print texture, factor 1 + c·n(uv)
  double grain_contrast = 0.0;
  Vec2 grain_offset = Vec2::Zero();
  // Tissue
  TissueOptics optics;
  TissueField field;            // per-point state; empty = `nominal` everywhere
  TissueState nominal;          // representative state (DSLR colour table range, scattering blur length)
  double film_cl_mol_cm = 0.0;  // HbFilm: concentration × double-pass path, M·cm (StO2 = nominal.sto2)
  std::shared_ptr<const NoiseTexture> skin_fine;  // surface texture (pores, relief): not blurred
  double skin_fine_contrast = 0.0;
  std::shared_ptr<const NoiseTexture> skin_deep;  // sub-surface texture, blurred by scattering
  double skin_deep_contrast = 0.0;
  // Specular (Blinn–Phong with Schlick Fresnel); 0 = matte.
  double specular_f0 = 0.0;
  double specular_exponent = 0.0;

  // Diffuse albedo of a flat material at uv (checker + grain), point-sampled.
  double flatAlbedo(const Vec2& uv, double footprint_mm) const;
  double grainFactor(const Vec2& uv, double footprint_mm) const;
};

struct SceneObject {
  std::string name;
  std::unique_ptr<Shape> shape;
  int material = 0;
  bool casts_shadow = true;
  Aabb box;
};

class Scene {
 public:
  int addMaterial(Material m);
  // Returns the object index; object id in ground-truth maps is index + 1 (0 = no object).
  int addObject(std::string name, std::unique_ptr<Shape> shape, int material, bool casts_shadow = true);

  bool intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const;
  // Any shadow-casting object between o and o + t_max·d? `leaving` (if ≥ 0): an object the ray is known
  // not to meet (it leaves that object's supporting plane at o, Hit::on_hull), not tested.
  bool occluded(const Vec3& o, const Vec3& d, double t_max, int leaving = -1) const;
  // How many shadow-casting objects there are besides `object`.
  int shadowCastersBesides(int object) const {
    return casters_ - (object >= 0 && objects_[size_t(object)].casts_shadow ? 1 : 0);
  }

  const std::vector<SceneObject>& objects() const { return objects_; }
  const std::vector<Material>& materials() const { return materials_; }
  const Material& materialOf(int object) const {
    return materials_[size_t(objects_[size_t(object)].material)];
  }
  bool hasTissue() const;
  bool hasSpecular() const;

 private:
  int casters_ = 0;  // objects that cast shadows
  std::vector<SceneObject> objects_;
  std::vector<Material> materials_;
};

}  // namespace mvhsi::sim
