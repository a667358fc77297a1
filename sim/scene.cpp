// SPDX-License-Identifier: Apache-2.0
#include "sim/scene.h"

#include <algorithm>
#include <cmath>

namespace mvhsi::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// Roots of a t² + b t + c = 0 in increasing order, numerically stable. False if none.
bool solveQuadratic(double a, double b, double c, double* t0, double* t1) {
  if (std::abs(a) < 1e-300) {
    if (std::abs(b) < 1e-300) return false;
    *t0 = *t1 = -c / b;
    return true;
  }
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0) return false;
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  double r0 = q / a, r1 = q != 0 ? c / q : r0;
  if (r0 > r1) std::swap(r0, r1);
  *t0 = r0;
  *t1 = r1;
  return true;
}

// The normal turned toward the incoming ray; *back is set when that needed a flip (the ray met the back
// face: the inside of an open cylinder, the underside of a board).
Vec3 facing(const Vec3& n, const Vec3& d, bool* back) {
  *back = n.dot(d) >= 0;
  return *back ? Vec3(-n) : n;
}
}  // namespace

bool Aabb::hit(const Vec3& o, const Vec3& inv_d, double tmax) const {
  double t0 = 0.0, t1 = tmax;
  for (int i = 0; i < 3; ++i) {
    double a = (lo[i] - o[i]) * inv_d[i];
    double b = (hi[i] - o[i]) * inv_d[i];
    if (a > b) std::swap(a, b);
    // NaN (0·inf) when the ray lies in a slab face: treat as inside.
    if (!(a <= b)) continue;
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

// --- RectShape -----------------------------------------------------------------------------------------

RectShape::RectShape(const Mat3& r, const Vec3& origin, double x0, double x1, double y0, double y1)
    : r_(r), origin_(origin), x0_(x0), x1_(x1), y0_(y0), y1_(y1) {}

bool RectShape::intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const {
  const Vec3 n = r_.col(2);
  const double denom = n.dot(d);
  if (std::abs(denom) < 1e-15) return false;
  const double t = n.dot(origin_ - o) / denom;
  if (!(t > t_min && t < t_max)) return false;
  const Vec3 p = o + t * d;
  const Vec3 rel = p - origin_;
  const double x = r_.col(0).dot(rel), y = r_.col(1).dot(rel);
  if (x < x0_ || x > x1_ || y < y0_ || y > y1_) return false;
  hit->t = t;
  hit->p = p;
  hit->back = denom >= 0;
  hit->n = hit->back ? Vec3(-n) : n;
  hit->on_hull = true;  // its own plane, from either side
  hit->uv = Vec2(x, y);
  return true;
}

Aabb RectShape::bounds() const {
  Aabb b;
  for (double x : {x0_, x1_})
    for (double y : {y0_, y1_}) b.add(origin_ + r_.col(0) * x + r_.col(1) * y);
  b.lo -= Vec3::Constant(1e-6);
  b.hi += Vec3::Constant(1e-6);
  return b;
}

// --- CylinderShape -------------------------------------------------------------------------------------

CylinderShape::CylinderShape(const Vec3& centre, const Vec3& axis, const Vec3& ref, double radius, double s0,
                             double s1)
    : c_(centre), a_(axis.normalized()), r_(radius), s0_(s0), s1_(s1) {
  ref_ = (ref - ref.dot(a_) * a_).normalized();
  b_ = a_.cross(ref_);
}

bool CylinderShape::intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const {
  const Vec3 w = o - c_;
  const Vec3 dp = d - d.dot(a_) * a_;
  const Vec3 wp = w - w.dot(a_) * a_;
  double t0, t1;
  if (!solveQuadratic(dp.squaredNorm(), 2.0 * dp.dot(wp), wp.squaredNorm() - r_ * r_, &t0, &t1)) return false;
  for (double t : {t0, t1}) {
    // One Newton step on |w⊥ + t d⊥|² = r² removes the rounding of the closed form (hits to ~1e-13 mm).
    const Vec3 q = wp + t * dp;
    const double f = q.squaredNorm() - r_ * r_, df = 2.0 * q.dot(dp);
    if (df != 0) t -= f / df;
    if (!(t > t_min && t < t_max)) continue;
    const Vec3 p = o + t * d;
    const Vec3 rel = p - c_;
    const double s = rel.dot(a_);
    if (s < s0_ || s > s1_) continue;
    const Vec3 radial = (rel - s * a_) / r_;
    hit->t = t;
    hit->p = p;
    hit->n = facing(radial, d, &hit->back);
    hit->uv = Vec2(r_ * std::atan2(rel.dot(b_), rel.dot(ref_)), s);
    return true;
  }
  return false;
}

Aabb CylinderShape::bounds() const {
  Aabb b;
  for (double s : {s0_, s1_}) {
    const Vec3 c = c_ + s * a_;
    for (int i = 0; i < 3; ++i) {
      // Extent of a circle of radius r with normal a along axis i: r·sqrt(1 − a_i²).
      const double e = r_ * std::sqrt(std::max(0.0, 1.0 - a_[i] * a_[i]));
      Vec3 lo = c, hi = c;
      lo[i] -= e;
      hi[i] += e;
      b.add(lo);
      b.add(hi);
    }
  }
  b.lo -= Vec3::Constant(1e-6);
  b.hi += Vec3::Constant(1e-6);
  return b;
}

// --- CapsuleShape --------------------------------------------------------------------------------------

CapsuleShape::CapsuleShape(const Vec3& a, const Vec3& b, const Vec3& ref, double radius)
    : a_(a), b_(b), r_(radius) {
  axis_ = (b - a).normalized();
  len_ = (b - a).norm();
  ref_ = (ref - ref.dot(axis_) * axis_).normalized();
  bref_ = axis_.cross(ref_);
}

bool CapsuleShape::intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const {
  double best = kInf;
  Vec3 best_n = Vec3::UnitZ();
  // Body (infinite cylinder clipped to 0 ≤ s ≤ L), entry root only: rays start outside.
  const Vec3 w = o - a_;
  const Vec3 dp = d - d.dot(axis_) * axis_;
  const Vec3 wp = w - w.dot(axis_) * axis_;
  double t0, t1;
  if (solveQuadratic(dp.squaredNorm(), 2.0 * dp.dot(wp), wp.squaredNorm() - r_ * r_, &t0, &t1)) {
    const double s = (w + t0 * d).dot(axis_);
    if (t0 > t_min && t0 < t_max && s >= 0 && s <= len_) {
      best = t0;
      best_n = (wp + t0 * dp) / r_;
    }
  }
  // End spheres.
  for (const Vec3* c : {&a_, &b_}) {
    const Vec3 oc = o - *c;
    double s0, s1;
    if (!solveQuadratic(1.0, 2.0 * oc.dot(d), oc.squaredNorm() - r_ * r_, &s0, &s1)) continue;
    if (s0 > t_min && s0 < t_max && s0 < best) {
      const Vec3 p = o + s0 * d;
      const double s = (p - a_).dot(axis_);
      // Only the outer hemisphere of each cap belongs to the surface.
      if ((c == &a_ && s <= 0) || (c == &b_ && s >= len_)) {
        best = s0;
        best_n = (p - *c) / r_;
      }
    }
  }
  if (!(best < kInf)) return false;
  hit->t = best;
  hit->p = o + best * d;
  hit->n = facing(best_n.normalized(), d, &hit->back);
  const Vec3 rel = hit->p - a_;
  hit->uv = Vec2(r_ * std::atan2(rel.dot(bref_), rel.dot(ref_)), rel.dot(axis_));
  return true;
}

Aabb CapsuleShape::bounds() const {
  Aabb b;
  b.add(a_ - Vec3::Constant(r_));
  b.add(a_ + Vec3::Constant(r_));
  b.add(b_ - Vec3::Constant(r_));
  b.add(b_ + Vec3::Constant(r_));
  return b;
}

// --- WoundSurfaceShape ---------------------------------------------------------------------------------

WoundSurfaceShape::WoundSurfaceShape(const Mat3& r, const Vec3& origin, const WoundGeometry& g)
    : r_(r),
      origin_(origin),
      g_(g),
      inv_axes_(1.0 / g.ax, 1.0 / g.ay, 1.0 / g.az),
      ca_(std::cos(g.angle_rad)),
      sa_(std::sin(g.angle_rad)) {
  const double rm = g.rho_max;
  zmax_ = g.az * (1.0 - std::sqrt(1.0 - rm * rm)) + g.depth;
  // Bound of |∇z| over the crater footprint (dome slope at the domain edge + steepest crater wall): used
  // as the Lipschitz constant of the ray-march, so a step never jumps over the surface.
  const double dome_grad = g.az * rm / (std::min(g.ax, g.ay) * std::sqrt(1.0 - rm * rm));
  grad_max_crater_ = dome_grad + g.depth * g.exponent / std::min(g.wa, g.wb);
  // Concavity bound of the crater term w = D·(1 − r2^m), m = exponent/2, r2 = (u/wa)² + (v/wb)² < 1:
  //   −∇²w = D·m·[(m−1)·r2^(m−2)·∇r2∇r2ᵀ + r2^(m−1)·diag(2/wa², 2/wb²)],  |∇r2|² ≤ 4·r2/wmin²,
  // so for m ≥ 1 its largest eigenvalue is ≤ D·m·(4(m−1) + 2)/wmin² (rotation does not change it). For
  // m < 1 the Hessian is unbounded at the centre, and for D < 0 the term is convex-up the other way: the
  // march then falls back to the Lipschitz steps alone.
  const double m = 0.5 * g.exponent, wmin = std::min(g.wa, g.wb);
  crater_concavity_ =
      (m >= 1.0 && g.depth >= 0.0) ? g.depth * m * (4.0 * (m - 1.0) + 2.0) / (wmin * wmin) : -1.0;
}

double WoundSurfaceShape::dome(double x, double y, double* zx, double* zy) const {
  const double q = std::max(1e-12, 1.0 - (x / g_.ax) * (x / g_.ax) - (y / g_.ay) * (y / g_.ay));
  const double sq = std::sqrt(q);
  if (zx) *zx = g_.az * x / (g_.ax * g_.ax * sq);
  if (zy) *zy = g_.az * y / (g_.ay * g_.ay * sq);
  return g_.az * (1.0 - sq);
}

double WoundSurfaceShape::crater(double x, double y, double* wx, double* wy) const {
  const double c = ca_, s = sa_;
  const double u = c * (x - g_.cx) + s * (y - g_.cy);
  const double v = -s * (x - g_.cx) + c * (y - g_.cy);
  const double r2 = (u / g_.wa) * (u / g_.wa) + (v / g_.wb) * (v / g_.wb);
  if (r2 >= 1.0) {
    if (wx) *wx = 0;
    if (wy) *wy = 0;
    return 0.0;
  }
  const double n = g_.exponent;
  const double rn2 = n == 4.0 ? r2 : n == 2.0 ? 1.0 : std::pow(r2, 0.5 * n - 1.0);  // ρ^(n−2)
  if (wx || wy) {
    // dw/du = −depth·n·ρ^(n−2)·u/wa², dw/dv likewise; rotate back to x, y.
    const double du = -g_.depth * n * rn2 * u / (g_.wa * g_.wa);
    const double dv = -g_.depth * n * rn2 * v / (g_.wb * g_.wb);
    if (wx) *wx = du * c - dv * s;
    if (wy) *wy = du * s + dv * c;
  }
  return g_.depth * (1.0 - rn2 * r2);
}

double WoundSurfaceShape::height(double x, double y, double* zx, double* zy) const {
  double dx = 0, dy = 0, wx = 0, wy = 0;
  const double z = dome(x, y, &dx, &dy) + crater(x, y, &wx, &wy);
  if (zx) *zx = dx + wx;
  if (zy) *zy = dy + wy;
  return z;
}

bool WoundSurfaceShape::intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const {
  const Vec3 ol = r_.transpose() * (o - origin_);
  const Vec3 dl = r_.transpose() * d;
  // Scaled coordinates: the ellipsoid below is the unit sphere about (0, 0, 1), the domain a cylinder.
  const Vec3 oo(ol.x() * inv_axes_.x(), ol.y() * inv_axes_.y(), (ol.z() - g_.az) * inv_axes_.z());
  const Vec3 dd(dl.x() * inv_axes_.x(), dl.y() * inv_axes_.y(), dl.z() * inv_axes_.z());
  auto point = [&](double s) { return Vec3(ol + s * dl); };
  auto F = [&](double s) {
    const Vec3 p = point(s);
    return p.z() - height(p.x(), p.y());
  };
  auto finish = [&](double s, const Vec3& n_local) {
    hit->t = s;
    hit->p = o + s * d;
    hit->n = facing(r_ * n_local.normalized(), d, &hit->back);
    const Vec3 p = point(s);
    hit->uv = Vec2(p.x(), p.y());
    return true;
  };
  // Entering through the dome outside the crater at the ellipsoid root s: the surface IS the dome there
  // (the ellipsoid's half z < az). One Newton step on the ellipsoid's implicit form |oo + s·dd|² = 1
  // removes the rounding of the closed-form root (no square root, unlike a step on z − dome(x, y)); the
  // normal is the implicit form's gradient, parallel to the dome's (z_x, z_y, −1) there.
  auto domeHit = [&](double s) {
    const Vec3 e = oo + s * dd;
    const double de = 2.0 * e.dot(dd);
    if (de != 0) s -= (e.squaredNorm() - 1.0) / de;
    const Vec3 q = point(s);
    finish(s, Vec3(q.x() * inv_axes_.x() * inv_axes_.x(), q.y() * inv_axes_.y() * inv_axes_.y(),
                   (q.z() - g_.az) * inv_axes_.z() * inv_axes_.z()));
    // The solid lies inside the ellipsoid, so the ellipsoid's tangent plane at a dome point supports it.
    hit->on_hull = !hit->back;
    hit->patch = kDome;
    return true;
  };
  // Every surface point lies on (dome) or inside (crater, side wall) the ellipsoid
  // (x/ax)² + (y/ay)² + ((z − az)/az)² = 1, so only the part of the ray inside it can hit: rays that miss
  // it, or leave it (shadow rays from the dome), are rejected at once.
  const double qa = dd.squaredNorm(), qb = 2.0 * oo.dot(dd), qc = oo.squaredNorm() - 1.0;
  // A ray outside the ellipsoid at t_min and moving away from its centre there has both roots at or before
  // t_min: a shadow ray leaving the dome (two thirds of the wound shot's shadow rays), told without the
  // square root and divisions of the roots.
  if (qa > 0.0 && (qa * t_min + qb) * t_min + qc >= 0.0 && 2.0 * qa * t_min + qb >= 0.0) return false;
  double sd0, sd1;
  if (!solveQuadratic(qa, qb, qc, &sd0, &sd1)) return false;
  // Leaving the ellipsoid before t_min or entering it after t_max: no hit.
  if (sd1 <= t_min || sd0 >= t_max) return false;
  // Most camera rays enter the ellipsoid strictly inside the domain cylinder and the slab, after t_min
  // (and, from the test above, before t_max): the entry is then the first point of the ray inside all of them
  // (each is convex), which is the general case below with a0 == sd0, decided without solving the cylinder
  // and the slab.
  if (sd0 > t_min && sd0 < sd1) {
    const Vec3 e = oo + sd0 * dd;
    const Vec3 p = point(sd0);
    if (e.x() * e.x() + e.y() * e.y() < g_.rho_max * g_.rho_max && p.z() > 0.0 && p.z() < zmax_ &&
        p.z() < g_.az && crater(p.x(), p.y()) == 0.0)
      return domeHit(sd0);
  }
  double s_in, s0, s1;
  if (!domainInterval(ol, dl, oo, dd, t_min, t_max, &s_in, &s0, &s1)) return false;
  const double a0 = std::max(s0, sd0), b0 = std::min(s1, sd1);
  if (!(a0 < b0)) return false;
  if (a0 == sd0) {
    const Vec3 p = point(sd0);
    if (crater(p.x(), p.y()) == 0.0 && p.z() < g_.az) return domeHit(sd0);
  } else if (F(a0) >= 0) {
    // Starting below the surface: through the side wall of the cut dome, or a ray starting inside the
    // solid (no hit).
    if (a0 != s_in) return false;
    const Vec3 p = point(a0);
    finish(a0, Vec3(p.x() / (g_.ax * g_.ax), p.y() / (g_.ay * g_.ay), 0.0));
    hit->patch = kWall;
    return true;
  }
  double sh;
  if (!craterRoot(ol, dl, a0, b0, &sh)) return false;
  const Vec3 q = point(sh);
  double dx, dy, wx, wy;
  dome(q.x(), q.y(), &dx, &dy);  // height()'s two terms, the crater's also for the patch
  const double w = crater(q.x(), q.y(), &wx, &wy);
  finish(sh, Vec3(dx + wx, dy + wy, -1.0));
  hit->patch = w != 0.0 ? kCrater : kDome;  // w ≠ 0 exactly inside the rim
  return true;
}

// The part of the local ray inside the domain — the elliptic cylinder (x/ax)²+(y/ay)² ≤ rho_max² along local
// z and the slab 0 ≤ z ≤ zmax — within [t_min, t_max]: [*s0, *s1], and where it enters the cylinder (*s_in);
// false when it is empty.
bool WoundSurfaceShape::domainInterval(const Vec3& ol, const Vec3& dl, const Vec3& oo, const Vec3& dd,
                                       double t_min, double t_max, double* s_in_out, double* s0,
                                       double* s1) const {
  double s_in = -kInf, s_out = kInf;
  {
    const double a = dd.x() * dd.x() + dd.y() * dd.y();
    const double b = 2.0 * (oo.x() * dd.x() + oo.y() * dd.y());
    const double c = oo.x() * oo.x() + oo.y() * oo.y() - g_.rho_max * g_.rho_max;
    if (a < 1e-18) {
      if (c > 0) return false;
    } else if (!solveQuadratic(a, b, c, &s_in, &s_out)) {
      return false;
    }
  }
  // Slab 0 ≤ z ≤ zmax.
  double s_lo = -kInf, s_hi = kInf;
  if (std::abs(dl.z()) > 1e-15) {
    s_lo = (0.0 - ol.z()) / dl.z();
    s_hi = (zmax_ - ol.z()) / dl.z();
    if (s_lo > s_hi) std::swap(s_lo, s_hi);
  } else if (ol.z() < 0 || ol.z() > zmax_) {
    return false;
  }
  *s_in_out = s_in;
  *s0 = std::max({s_in, s_lo, t_min});
  *s1 = std::min({s_out, s_hi, t_max});
  return *s0 < *s1;
}

// The first root of F = z − h(x, y) along the local ray ol + s·dl in [s_start, s_end], where F(s_start) < 0.
bool WoundSurfaceShape::craterRoot(const Vec3& ol, const Vec3& dl, double s_start, double s_end,
                                   double* root) const {
  // Safe-step ray march (never steps over the first root), then bracketed Newton steps to 1e-12 mm.
  // Each step is the larger of two lower bounds on the distance to the next root of F = z − h:
  //  - Lipschitz: |F'| ≤ lip, so F < 0 on [s, s − f/lip).
  //  - Curvature: h = dome + w with the dome convex, w ≥ 0 and w concave inside the crater with
  //    −w'' ≤ crater_concavity_ along unit (x, y) directions (its rim is a convex kink, which only raises
  //    h), so h(s + δ) ≥ h(s) + h'(s)·δ − ½K·δ², K = crater_concavity_·|d_xy|², i.e.
  //    F(s + δ) ≤ f + f'·δ + ½K·δ²: no root before that quadratic's positive root. Outside the crater
  //    K = 0 (h ≥ the dome's tangent), so a ray there with f' ≤ 0 never reaches the surface.
  // The curvature step is what makes shadow rays leaving the crater floor cheap: starting on the surface
  // (f ≈ 0, f' < 0) the Lipschitz steps only grow geometrically from 1e-5 mm, while the quadratic bound
  // clears the whole crater in one or two steps. Both bounds are exact, so the root found is the same.
  const double dxy2 = dl.x() * dl.x() + dl.y() * dl.y();
  const double lip = std::abs(dl.z()) + grad_max_crater_ * std::sqrt(dxy2);
  const bool curvature = crater_concavity_ >= 0.0;
  // F and F' at s; `in_crater` false only where the crater term and its gradient are exactly zero.
  auto FD = [&](double s, double* df, bool* in_crater) {
    const Vec3 p = ol + s * dl;
    double dx, dy, wx, wy;
    const double w = crater(p.x(), p.y(), &wx, &wy);
    const double z = dome(p.x(), p.y(), &dx, &dy) + w;
    *df = dl.z() - (dx + wx) * dl.x() - (dy + wy) * dl.y();
    *in_crater = w != 0.0 || wx != 0.0 || wy != 0.0;
    return p.z() - z;
  };
  double df;
  bool in_crater;
  double s = s_start, f = FD(s, &df, &in_crater);
  double s_prev = s;
  for (int it = 0; it < 4000 && f < 0; ++it) {
    s_prev = s;
    double step = -f / lip;
    if (curvature) {
      const double k = in_crater ? crater_concavity_ * dxy2 : 0.0;
      if (k > 0.0) {
        // Positive root of f + df·δ + ½k·δ² (f < 0), in the cancellation-free form for each sign of df.
        const double sq = std::sqrt(df * df - 2.0 * k * f);
        step = std::max(step, df >= 0 ? -2.0 * f / (df + sq) : (sq - df) / k);
      } else if (df > 0.0) {
        step = std::max(step, -f / df);
      } else {
        return false;  // outside the crater, moving away from the convex dome
      }
    }
    s += std::max(step, 1e-5);
    if (s > s_end) return false;
    f = FD(s, &df, &in_crater);
  }
  if (f < 0) return false;
  // The root in [a, b] (F(a) < 0 ≤ F(b)) by Newton steps on F from b, kept inside the shrinking bracket (a
  // step that would leave it — near the crater rim's kink — bisects instead), to 1e-12 mm: 4–5 evaluations
  // per hit (regula falsi, Illinois, would take ~20).
  double a = s_prev, b = s, sh = s;
  for (int it = 0; it < 200; ++it) {
    double next = df != 0.0 ? sh - f / df : 0.5 * (a + b);
    if (!(next > a && next < b)) next = 0.5 * (a + b);
    const double moved = std::abs(next - sh);
    sh = next;
    f = FD(sh, &df, &in_crater);
    if (f >= 0)
      b = sh;
    else
      a = sh;
    if (moved < 1e-12 || b - a < 1e-12) break;
  }
  *root = sh;
  return true;
}

bool WoundSurfaceShape::surfaceAt(const Vec3& q, const Vec3& d, uint8_t patch, Hit* hit) const {
  if (patch != kDome && patch != kCrater) return false;
  const Vec3 ql = r_.transpose() * (q - origin_);
  const double x = ql.x(), y = ql.y();
  const double ex = x * inv_axes_.x(), ey = y * inv_axes_.y();
  if (!(ex * ex + ey * ey < g_.rho_max * g_.rho_max)) return false;  // beyond the cut: the wall's crease
  double wx, wy;
  const double w = crater(x, y, &wx, &wy);
  if ((w != 0.0) != (patch == kCrater)) return false;  // the crater's rim lies between
  // The normals as in intersect(): on the dome its ellipsoid's implicit form's gradient (parallel to
  // (z_x, z_y, −1)), in the crater height()'s gradient.
  Vec3 n_local;
  double z;
  if (patch == kDome) {
    z = dome(x, y);
    n_local = Vec3(x * inv_axes_.x() * inv_axes_.x(), y * inv_axes_.y() * inv_axes_.y(),
                   (z - g_.az) * inv_axes_.z() * inv_axes_.z());
  } else {
    double dx, dy;
    z = dome(x, y, &dx, &dy) + w;
    n_local = Vec3(dx + wx, dy + wy, -1.0);
  }
  hit->p = origin_ + r_ * Vec3(x, y, z);
  hit->n = facing(r_ * n_local.normalized(), d, &hit->back);
  hit->uv = Vec2(x, y);
  hit->on_hull = patch == kDome && !hit->back;
  hit->patch = patch;
  return true;
}

Aabb WoundSurfaceShape::bounds() const {
  Aabb b;
  const double ex = g_.ax * g_.rho_max, ey = g_.ay * g_.rho_max;
  for (double x : {-ex, ex})
    for (double y : {-ey, ey})
      for (double z : {0.0, zmax_}) b.add(origin_ + r_ * Vec3(x, y, z));
  b.lo -= Vec3::Constant(1e-6);
  b.hi += Vec3::Constant(1e-6);
  return b;
}

// --- Materials & scene ---------------------------------------------------------------------------------

double Checker::at(const Vec2& uv) const {
  if (!enabled()) return white;
  const long i = long(std::floor((uv.x() - origin.x()) / square_mm)) + 1;
  const long j = long(std::floor((uv.y() - origin.y()) / square_mm)) + 1;
  if (i < 0 || j < 0 || i >= squares_x || j >= squares_y) return white;
  return ((i + j) & 1) == 0 ? black : white;
}

double Material::grainFactor(const Vec2& uv, double footprint_mm) const {
  if (!grain || grain_contrast == 0.0) return 1.0;
  return 1.0 + grain_contrast * grain->sample(uv + grain_offset, footprint_mm);
}

double Material::flatAlbedo(const Vec2& uv, double footprint_mm) const {
  const double base = checker.enabled() ? checker.at(uv) : albedo;
  return base * grainFactor(uv, footprint_mm);
}

int Scene::addMaterial(Material m) {
  materials_.push_back(std::move(m));
  return int(materials_.size()) - 1;
}

int Scene::addObject(std::string name, std::unique_ptr<Shape> shape, int material, bool casts_shadow) {
  SceneObject o;
  o.name = std::move(name);
  o.box = shape->bounds();
  o.shape = std::move(shape);
  o.material = material;
  o.casts_shadow = casts_shadow;
  if (casts_shadow) ++casters_;
  objects_.push_back(std::move(o));
  return int(objects_.size()) - 1;
}

bool Scene::intersect(const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) const {
  Vec3 inv;
  bool have_inv = false;
  bool any = false;
  for (size_t i = 0; i < objects_.size(); ++i) {
    if (!objects_[i].shape->rejectsAsFastAsItsBox()) {
      if (!have_inv) inv = Vec3(1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z()), have_inv = true;
      if (!objects_[i].box.hit(o, inv, t_max)) continue;
    }
    Hit h;
    if (objects_[i].shape->intersect(o, d, t_min, t_max, &h)) {
      h.object = int(i);
      *hit = h;
      t_max = h.t;
      any = true;
    }
  }
  return any;
}

bool Scene::occluded(const Vec3& o, const Vec3& d, double t_max, int leaving) const {
  // Shadow rays start on a surface, mostly inside the box of the object they start on, where the slab test
  // always passes: it (and the reciprocal direction) is needed only for the other boxes.
  Vec3 inv;
  bool have_inv = false;
  for (size_t i = 0; i < objects_.size(); ++i) {
    const SceneObject& obj = objects_[i];
    if (!obj.casts_shadow || int(i) == leaving) continue;
    if (!obj.shape->rejectsAsFastAsItsBox() && !obj.box.contains(o)) {
      if (!have_inv) inv = Vec3(1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z()), have_inv = true;
      if (!obj.box.hit(o, inv, t_max)) continue;
    }
    Hit h;
    if (obj.shape->intersect(o, d, 1e-6, t_max, &h)) return true;
  }
  return false;
}

bool Scene::hasTissue() const {
  return std::any_of(materials_.begin(), materials_.end(),
                     [](const Material& m) { return m.kind == SpectralKind::Tissue; });
}

bool Scene::hasSpecular() const {
  return std::any_of(materials_.begin(), materials_.end(),
                     [](const Material& m) { return m.specular_f0 > 0; });
}

}  // namespace mvhsi::sim
