// SPDX-License-Identifier: Apache-2.0
#include "sim/checker_coverage.h"

#include <algorithm>
#include <cmath>

namespace mvhsi::sim {

namespace {

struct Pt {
  double x, y;
};
struct Poly {
  Pt v[12];
  int n = 0;
};

// Keeps the part of the polygon where a·p + c ≥ 0 (Sutherland–Hodgman, one edge).
Poly clip(const Poly& in, double ax, double ay, double c) {
  Poly out;
  for (int i = 0; i < in.n; ++i) {
    const Pt& p = in.v[i];
    const Pt& q = in.v[(i + 1) % in.n];
    const double fp = ax * p.x + ay * p.y + c, fq = ax * q.x + ay * q.y + c;
    if (fp >= 0) out.v[out.n++] = p;
    if ((fp >= 0) != (fq >= 0)) {
      const double t = fp / (fp - fq);
      out.v[out.n++] = Pt{p.x + (q.x - p.x) * t, p.y + (q.y - p.y) * t};
    }
  }
  return out;
}

double area(const Poly& p) {
  double a = 0;
  for (int i = 0; i < p.n; ++i) {
    const Pt& u = p.v[i];
    const Pt& w = p.v[(i + 1) % p.n];
    a += u.x * w.y - w.x * u.y;
  }
  return 0.5 * std::abs(a);
}

}  // namespace

double checkerCoverage(const Checker& c, const Vec2& uv_surface, const Eigen::Matrix2d& j) {
  // Work in board coordinates (first inner corner at 0); c.at() takes surface coordinates.
  Checker cb = c;
  cb.origin = Vec2::Zero();
  const Vec2 uv0 = uv_surface - c.origin;
  const double s = c.square_mm;
  const double hu = 0.5 * (std::abs(j(0, 0)) + std::abs(j(0, 1)));
  const double hv = 0.5 * (std::abs(j(1, 0)) + std::abs(j(1, 1)));
  const long ku0 = long(std::ceil((uv0.x() - hu) / s)), ku1 = long(std::floor((uv0.x() + hu) / s));
  const long kv0 = long(std::ceil((uv0.y() - hv) / s)), kv1 = long(std::floor((uv0.y() + hv) / s));
  const long nu = std::max(0L, ku1 - ku0 + 1), nv = std::max(0L, kv1 - kv0 + 1);
  if (nu == 0 && nv == 0) return cb.at(uv0);
  if (nu > 1 || nv > 1) {
    double acc = 0;
    for (int b = 0; b < 8; ++b)
      for (int a = 0; a < 8; ++a) {
        const Vec2 xi((a + 0.5) / 8 - 0.5, (b + 0.5) / 8 - 0.5);
        acc += cb.at(uv0 + j * xi);
      }
    return acc / 64.0;
  }
  Poly square;
  square.n = 4;
  square.v[0] = Pt{-0.5, -0.5};
  square.v[1] = Pt{0.5, -0.5};
  square.v[2] = Pt{0.5, 0.5};
  square.v[3] = Pt{-0.5, 0.5};
  const double U = ku0 * s, V = kv0 * s;
  // u(ξ) − U = J00 ξ + J01 η + (u0 − U), likewise v.
  const int su_list[2] = {-1, 1}, none[1] = {0};
  const int* su_set = nu ? su_list : none;
  const int* sv_set = nv ? su_list : none;
  const int nsu = nu ? 2 : 1, nsv = nv ? 2 : 1;
  double acc = 0;
  for (int a = 0; a < nsu; ++a) {
    const int su = su_set[a];
    for (int b = 0; b < nsv; ++b) {
      const int sv = sv_set[b];
      Poly p = square;
      if (su) p = clip(p, su * j(0, 0), su * j(0, 1), su * (uv0.x() - U));
      if (sv && p.n) p = clip(p, sv * j(1, 0), sv * j(1, 1), sv * (uv0.y() - V));
      if (p.n < 3) continue;
      const Vec2 probe(su ? U + su * 0.5 * s : uv0.x(), sv ? V + sv * 0.5 * s : uv0.y());
      acc += area(p) * cb.at(probe);
    }
  }
  return acc;
}

}  // namespace mvhsi::sim
