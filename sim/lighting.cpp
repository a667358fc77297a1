// SPDX-License-Identifier: Apache-2.0
#include "sim/lighting.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace mvhsi::sim {

namespace {

// Visible fraction of a uniform disc whose centre lies at normalised distance v (in disc radii, positive on
// the open side) of a straight edge: ½ + (v·√(1−v²) + asin v)/π.
double discFraction(double v) {
  if (v >= 1.0) return 1.0;
  if (v <= -1.0) return 0.0;
  return 0.5 + (v * std::sqrt(1.0 - v * v) + std::asin(v)) / M_PI;
}

// Distance of the line of sight (unit direction l) from an edge of direction e, where the crossing point
// lies `delta` mm inside along the in-plane direction u, in units of the ring's radius projected there
// (rho_scaled = ρ · distance fraction): with ν the unit normal of the plane through the edge and the line
// of sight, δ·|u·ν| over rho_scaled·√(1 − ν_z²). Written with the unnormalised c = e × l (ν = c/|c|),
// |c| cancels: δ·|u·c| / (rho_scaled·√(c_x² + c_y²)) — one square root and no normalisation.
inline double edgeDistance(double delta, const Vec3& e, const Vec3& u, const Vec3& l, double rho_scaled) {
  const Vec3 c = e.cross(l);
  const double cxy2 = c.x() * c.x() + c.y() * c.y();
  const double c2 = cxy2 + c.z() * c.z();
  if (c2 == 0.0) return 0.0;  // line of sight along the edge: ν undefined, the edge is met head-on
  const double perp = delta * std::abs(u.dot(c));
  const double den = rho_scaled * std::sqrt(cxy2);
  // The projected radius rho_scaled·√(1 − ν_z²) vanishes (the ring seen edge-on): a step at the edge.
  if (!(den > 1e-12 * std::sqrt(c2))) return perp >= 0 ? 1.0 : -1.0;
  return perp / den;
}

Vec3 unitOrZero(const Vec3& v) {
  const double n = v.norm();
  return n > 0 ? Vec3(v / n) : Vec3::Zero();
}

}  // namespace

LightModel::LightModel(const MirrorTube& tube, const RingLightConfig& config) : tube_(tube), config_(config) {
  const Vec3 a = tube_.nearPlane().n;
  for (int m = 0; m < 4; ++m) {
    const Vec3& nm = tube_.mirror(m).n;
    section_[m] = EdgeFrame{unitOrZero(a.cross(nm)), unitOrZero(-(nm - nm.dot(a) * a))};
    axial_[m] = EdgeFrame{unitOrZero(nm.cross(a)), unitOrZero(a - a.dot(nm) * nm)};
    for (int j = 0; j < 4; ++j) {
      const Vec3& nj = tube_.mirror(j).n;
      lateral_[m][j] = EdgeFrame{unitOrZero(nm.cross(nj)), unitOrZero(-(nj - nj.dot(nm) * nm))};
    }
  }
  const Vec3 centre(0.0, 0.0, config.z_mm);
  Vec3 ring[4];
  for (int j = 0; j < 4; ++j) {
    const double phi = M_PI / 4 + j * M_PI / 2;  // diagonals: never aligned with a mirror edge
    ring[j] = centre + config.radius_mm * Vec3(std::cos(phi), std::sin(phi), 0.0);
  }
  auto reflectAll = [&](const Vec3& x, const int8_t* ms, int n) {
    Vec3 v = x;
    for (int b = 0; b < n; ++b) v = tube_.mirror(ms[b]).reflectPoint(v);
    return v;
  };
  auto add = [&](int bounces, int m1, int m2, bool corner) {
    Path p;
    p.bounces = bounces;
    p.mirror[0] = int8_t(m1);
    p.mirror[1] = int8_t(m2);
    p.corner = corner;
    p.source = reflectAll(centre, p.mirror, bounces);
    p.axis = Vec3::UnitZ();
    for (int b = 0; b < bounces; ++b) p.axis = tube_.mirror(p.mirror[b]).reflectDir(p.axis);
    for (int j = 0; j < 4; ++j) p.samples[j] = reflectAll(ring[j], p.mirror, bounces);
    if (corner) {
      // Mean of the two orders' images (see visibilityCorner).
      const int8_t alt[2] = {int8_t(m2), int8_t(m1)};
      p.source = 0.5 * (p.source + reflectAll(centre, alt, bounces));
      for (int j = 0; j < 4; ++j) p.samples[j] = 0.5 * (p.samples[j] + reflectAll(ring[j], alt, bounces));
    }
    p.attenuation = std::pow(tube_.config().reflectivity, bounces);
    if (corner) {
      const Plane& pa = tube_.mirror(m1);
      const Plane& pb = tube_.mirror(m2);
      p.corner_e = pa.n.cross(pb.n).normalized();
      // A point on the corner line: solve n_a·x = d_a, n_b·x = d_b, e·x = 0.
      Mat3 mm;
      mm.row(0) = pa.n;
      mm.row(1) = pb.n;
      mm.row(2) = p.corner_e;
      p.corner_c0 = mm.inverse() * Vec3(pa.d, pb.d, 0.0);
      const Vec3 a = tube_.nearPlane().n;
      p.corner_u_ax = unitOrZero(a - a.dot(p.corner_e) * p.corner_e);
      p.corner_e_ax = unitOrZero(p.corner_e.cross(p.corner_u_ax));
    }
    paths_.push_back(p);
    assert(paths_.size() <= size_t(kMaxPaths));  // 1 + 4 + 4 + 4 paths
  };
  add(0, 0, 0, false);
  if (tube_.present()) {
    for (int m = 0; m < 4; ++m) add(1, m, 0, false);
    // Corners (one x-mirror and one y-mirror), each pair once.
    for (int mx = 0; mx < 2; ++mx)
      for (int my = 2; my < 4; ++my) add(2, mx, my, true);
    // Opposite (parallel) mirrors: the two orders are different light paths.
    add(2, kLeft, kRight, false);
    add(2, kRight, kLeft, false);
    add(2, kTop, kBottom, false);
    add(2, kBottom, kTop, false);
  }
}

double LightModel::annulusFraction(double v) const {
  // v is the edge distance in units of the outer radius; an annulus = outer disc minus inner disc.
  const double r2 = config_.radius_mm + 0.5 * config_.width_mm,
               r1 = config_.radius_mm - 0.5 * config_.width_mm;
  const double k = r1 / r2;
  if (k <= 0) return discFraction(v);
  return (discFraction(v) - k * k * discFraction(v / k)) / (1.0 - k * k);
}

double LightModel::visibility(const Path& path, const Vec3& p, double* s_exit) const {
  *s_exit = 1.0;
  if (!tube_.present()) return 1.0;
  if (path.corner) return visibilityCorner(path, p, s_exit);
  return visibilityOrdered(path.source, path.mirror, path.bounces, -1, p, s_exit);
}

double LightModel::visibilityCorner(const Path& path, const Vec3& p, double* s_exit) const {
  // Two reflections in perpendicular mirrors are a half-turn about their corner line: the unfolded line of
  // sight P → V meets the corner line, and the light runs P → far aperture → corner → near aperture → ring.
  // Which mirror a ring point meets first depends on its side of that line; both orders end at (nearly) the
  // same virtual source, so the corner itself is no edge. V is the mean of the two orders' images (they
  // differ by the mirrors' mrad non-perpendicularity, ~0.1 mm).
  const Plane& nearp = tube_.nearPlane();
  const Plane& farp = tube_.farPlane();
  const Vec3 a = nearp.n;
  if (farp.signedDistance(p) <= 0) return 0.0;
  const Vec3& e = path.corner_e;
  const Vec3& c0 = path.corner_c0;
  // Closest point C on the corner line to the line of sight P → V.
  const Vec3 v = path.source;
  const Vec3 l = (v - p).normalized();
  const double total = (v - p).norm();
  const Vec3 w = p - c0;
  const double b = l.dot(e), dd = l.dot(w), ee = e.dot(w);
  const double den = 1.0 - b * b;
  if (den < 1e-12) return 0.0;
  const double t_corner = (b * dd - ee) / den;  // parameter along e
  const Vec3 c = c0 + t_corner * e;
  const double s_los = (b * ee - dd) / den;  // parameter along l from P
  if (!(s_los > 0 && s_los < total)) return 0.0;
  const double rho = config_.radius_mm + 0.5 * config_.width_mm;  // outer radius of the annulus
  double worst = 1.0;
  auto edge = [&](double delta, const Vec3& edir, const Vec3& u, const Vec3& los, double dist) {
    worst = std::min(worst, edgeDistance(delta, edir, u, los, rho * (dist / total)));
  };
  auto section = [&](const Vec3& x, const Vec3& los, double dist) {
    int k = 0;
    double best = -tube_.mirror(0).signedDistance(x);
    for (int j = 1; j < 4; ++j) {
      const double mg = -tube_.mirror(j).signedDistance(x);
      if (mg < best) {
        best = mg;
        k = j;
      }
    }
    if (best < -rho) {
      worst = -1.0;
      return;
    }
    edge(best, section_[k].e, section_[k].u, los, dist);
  };
  // Far aperture on P → C.
  const Vec3 pc = c - p;
  const double sf = (farp.d - a.dot(p)) / a.dot(pc);
  if (!(sf > 0 && sf < 1)) return 0.0;
  *s_exit = sf * pc.norm() / total;
  section(p + sf * pc, l, sf * pc.norm());
  if (worst <= -1.0) return 0.0;
  // The corner point lies between the mirrors' near and far edges.
  edge(nearp.signedDistance(c), path.corner_e_ax, path.corner_u_ax, l, pc.norm());
  edge(-farp.signedDistance(c), path.corner_e_ax, -path.corner_u_ax, l, pc.norm());
  if (worst <= -1.0) return 0.0;
  // After the half-turn, C → ring centre enters through the near aperture.
  const Vec3 src(0.0, 0.0, config_.z_mm);
  const Vec3 cs = src - c;
  const double sn = (nearp.d - a.dot(c)) / a.dot(cs);
  if (!(sn > 0 && sn <= 1)) return 0.0;
  section(c + sn * cs, cs.normalized(), pc.norm() + sn * cs.norm());
  return annulusFraction(worst);
}

double LightModel::visibilityOrdered(const Vec3& source, const int8_t* mirrors, int bounces,
                                     int skip_corner_with, const Vec3& p, double* s_exit) const {
  const Plane& nearp = tube_.nearPlane();
  const Plane& farp = tube_.farPlane();
  const Vec3 a = nearp.n;
  if (farp.signedDistance(p) <= 0) return 0.0;  // objects live beyond the far end
  const double total = (source - p).norm();
  const double rho = config_.radius_mm + 0.5 * config_.width_mm;  // outer radius of the annulus
  double worst = 1.0;  // smallest normalised edge distance along the path
  // Normalised distance of the line of sight (direction l, at unfolded distance `dist` from P) from an
  // edge with direction e, where the crossing point lies `delta` mm inside along in-plane direction u.
  auto edge = [&](double delta, const Vec3& e, const Vec3& u, const Vec3& l, double dist) {
    worst = std::min(worst, edgeDistance(delta, e, u, l, rho * (dist / total)));
  };
  // Margin of a crossing on an end plane (normal a): nearest side of the square section.
  auto section = [&](const Vec3& x, const Vec3& l, double dist) {
    int k = 0;
    double best = -tube_.mirror(0).signedDistance(x);
    for (int j = 1; j < 4; ++j) {
      const double m = -tube_.mirror(j).signedDistance(x);
      if (m < best) {
        best = m;
        k = j;
      }
    }
    if (best < -rho) {
      worst = -1.0;
      return;
    }
    edge(best, section_[k].e, section_[k].u, l, dist);
  };

  Vec3 x = p;
  Vec3 target = source;
  double travelled = 0.0;
  // 1. Leave through the far aperture.
  {
    const Vec3 seg = target - x;
    const double den = a.dot(seg);
    if (den >= 0) return 0.0;
    const double s = (farp.d - a.dot(x)) / den;
    if (!(s > 0 && s < 1)) return 0.0;
    *s_exit = s;
    section(x + s * seg, seg / seg.norm(), s * seg.norm());
    if (worst <= -1.0) return 0.0;
  }
  // 2. The mirrors, last-hit-by-the-light first.
  for (int b = bounces - 1; b >= 0; --b) {
    const int m = mirrors[b];
    // In a corner path the shared corner line is not an edge (see Path::corner).
    const int skip = skip_corner_with < 0 ? -1 : (m == mirrors[0] ? mirrors[1] : mirrors[0]);
    const Plane& pl = tube_.mirror(m);
    const Vec3 seg = target - x;
    const double den = pl.n.dot(seg);
    if (den <= 0) return 0.0;
    const double s = (pl.d - pl.n.dot(x)) / den;
    // s ≈ 0 when the previous bounce was on the shared corner line itself (both planes meet there).
    if (!(s > -1e-9 && s < 1)) return 0.0;
    const double seg_len = seg.norm();
    const Vec3 l = seg / seg_len;
    const Vec3 q = x + s * seg;
    const double dist = travelled + s * seg_len;
    // Axial: between the near and far edges of the mirror.
    const double near_margin = nearp.signedDistance(q), far_margin = -farp.signedDistance(q);
    if (near_margin < -rho || far_margin < -rho) return 0.0;
    edge(near_margin, axial_[m].e, axial_[m].u, l, dist);
    edge(far_margin, axial_[m].e, -axial_[m].u, l, dist);
    // Lateral: inside the neighbouring mirrors (the tube's corner lines).
    for (int j = 0; j < 4; ++j) {
      if (j == m || j == skip) continue;
      const Plane& pj = tube_.mirror(j);
      const double margin = -pj.signedDistance(q);
      if (margin < -rho) return 0.0;
      if (margin > 2.0 * rho) continue;  // far from that corner: cannot limit the path
      edge(margin, lateral_[m][j].e, lateral_[m][j].u, l, dist);
    }
    if (worst <= -1.0) return 0.0;
    travelled = dist;
    x = q;
    target = pl.reflectPoint(target);
  }
  // 3. Enter through the near aperture (target is now the real ring centre, in front of the tube).
  {
    const Vec3 seg = target - x;
    const double den = a.dot(seg);
    if (den >= 0) return 0.0;
    const double s = (nearp.d - a.dot(x)) / den;
    if (!(s > 0 && s <= 1)) return 0.0;
    const double seg_len = seg.norm();
    section(x + s * seg, seg / seg_len, travelled + s * seg_len);
  }
  return annulusFraction(worst);
}

namespace {

// x^e for x in [0, 1]: by squaring when e is a whole number (the materials' exponents are: 25, 30, 150),
// std::pow otherwise (which would be a tenth of the specular shading's cost).
double powExponent(double x, double e) {
  if (!(e >= 0.0 && e <= 1024.0 && e == std::floor(e))) return std::pow(x, e);
  double result = 1.0, base = x;
  for (unsigned k = unsigned(e); k != 0; k >>= 1) {
    if (k & 1u) result *= base;
    base *= base;
  }
  return result;
}

// Blinn–Phong with Schlick's Fresnel, normalised by (e + 8)/(8π), for light of weight × cosine `wc` from
// direction l (all unit vectors).
double specular(const Material& m, double wc, const Vec3& l, const Vec3& n, const Vec3& to_viewer) {
  const Vec3 h = (l + to_viewer).normalized();
  const double nh = std::max(0.0, n.dot(h));
  const double hv = std::max(0.0, h.dot(to_viewer));
  const double x = 1.0 - hv, x2 = x * x;
  const double f = m.specular_f0 + (1.0 - m.specular_f0) * (x2 * x2 * x);
  const double e = m.specular_exponent;
  return wc * f * (e + 8.0) / (8.0 * M_PI) * powExponent(nh, e);
}

}  // namespace

double LightModel::emission(double cos_e) const {
  return config_.emission_power == 2.0 ? cos_e * cos_e : std::pow(cos_e, config_.emission_power);
}

int LightModel::openRingSamples(const Path& path, const Vec3& p, const Vec3& n, double s_exit,
                                const Scene& scene, int hull_object) const {
  int open = 0;
  const Vec3 start = p + 1e-4 * n;
  // From a point on a supporting plane of its object (the wound dome, a board), rays leaving the plane
  // cannot meet that object: with no other shadow caster they are open without a test (most of a wound
  // shot's 14 M shadow rays).
  const bool alone = hull_object >= 0 && scene.shadowCastersBesides(hull_object) == 0;
  for (int j = 0; j < 4; ++j) {
    const Vec3 sv = path.samples[j] - start;
    const bool leaves = hull_object >= 0 && sv.dot(n) > 0.0;
    if (leaves && alone) {
      ++open;
      continue;
    }
    const double len = sv.norm();
    if (!scene.occluded(start, sv / len, s_exit * len, leaves ? hull_object : -1)) ++open;
  }
  return open;
}

Irradiance LightModel::evaluate(const Vec3& p, const Vec3& n, const Vec3& to_viewer, const Scene* scene,
                                const Material* material, PathSet* set, int hull_object) const {
  Irradiance out;
  if (set) *set = PathSet{};
  const bool spec = material && material->specular_f0 > 0 && material->specular_exponent > 0;
  for (size_t k = 0; k < paths_.size(); ++k) {
    const Path& path = paths_[k];
    // The cosines first: a path behind the surface or outside the ring's emission needs no visibility.
    const Vec3 lv = path.source - p;
    const double r2 = lv.squaredNorm();
    const double r = std::sqrt(r2);
    const Vec3 l = lv / r;
    const double cos_n = n.dot(l);
    if (cos_n <= 0) continue;
    const double cos_e = -path.axis.dot(l);
    if (cos_e <= 0) continue;
    double s_exit;
    double vis = visibility(path, p, &s_exit);
    if (vis <= 0) continue;
    const double em = emission(cos_e);
    double w = path.attenuation * vis * em / r2;
    if (scene && config_.shadows) {
      const int open = openRingSamples(path, p, n, s_exit, *scene, hull_object);
      if (open == 0) continue;
      w *= open / 4.0;
      if (set && open < 4) set->partial |= 1u << k;
    }
    if (set) (vis < 1.0 ? set->partial : set->full) |= 1u << k;
    out.diffuse += w * cos_n;
    if (spec) out.specular += specular(*material, w * cos_n, l, n, to_viewer);
  }
  return out;
}

void LightModel::pathWeights(const Vec3& p, const Vec3& n, const Scene* scene, float* w, PathSet* set,
                             int hull_object) const {
  if (set) *set = PathSet{};
  for (size_t k = 0; k < paths_.size(); ++k) {
    const Path& path = paths_[k];
    w[k] = 0.0f;
    const Vec3 lv = path.source - p;
    const double r2 = lv.squaredNorm();
    const Vec3 l = lv / std::sqrt(r2);
    const double cos_e = -path.axis.dot(l);
    if (cos_e <= 0) continue;  // outside the ring's emission: no visibility needed
    double s_exit;
    const double vis = visibility(path, p, &s_exit);
    if (vis <= 0) continue;
    const double em = emission(cos_e);
    double wk = path.attenuation * vis * em / r2;
    if (scene && config_.shadows) {
      if (n.dot(l) <= 0.0) {
        w[k] = std::numeric_limits<float>::quiet_NaN();
        if (set) set->partial |= 1u << k;  // unknown: never "smooth"
        continue;
      }
      const int open = openRingSamples(path, p, n, s_exit, *scene, hull_object);
      if (open == 0) continue;
      wk *= open / 4.0;
      if (set && open < 4) set->partial |= 1u << k;
    }
    if (set) (vis < 1.0 ? set->partial : set->full) |= 1u << k;
    w[k] = float(wk);
  }
}

bool LightModel::fromWeights(const Vec3& p, const Vec3& n, const Vec3& to_viewer, const float* w,
                             const Material* material, Irradiance* result) const {
  Irradiance out;
  const bool spec = material && material->specular_f0 > 0 && material->specular_exponent > 0;
  for (size_t k = 0; k < paths_.size(); ++k) {
    if (w[k] == 0.0f) continue;
    const Path& path = paths_[k];
    const Vec3 l = (path.source - p).normalized();
    const double cos_n = n.dot(l);
    if (cos_n <= 0) continue;
    if (std::isnan(w[k])) return false;
    out.diffuse += w[k] * cos_n;
    if (spec) out.specular += specular(*material, w[k] * cos_n, l, n, to_viewer);
  }
  *result = out;
  return true;
}

double LightModel::referenceIrradiance(double z_ref_mm) const {
  return evaluate(Vec3(0, 0, z_ref_mm), Vec3(0, 0, -1), Vec3(0, 0, -1), nullptr, nullptr).diffuse;
}

}  // namespace mvhsi::sim
