// SPDX-License-Identifier: Apache-2.0
#include "sim/mirror_tube.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

namespace mvhsi::sim {

namespace {
const char* const kMirrorNames[4] = {"left", "right", "top", "bottom"};
const Vec3 kNominalNormal[4] = {Vec3(-1, 0, 0), Vec3(1, 0, 0), Vec3(0, -1, 0), Vec3(0, 1, 0)};
}  // namespace

MirrorTube::MirrorTube(const TubeConfig& config) : config_(config) {
  const double mr = 1e-3;
  rotation_ = (Eigen::AngleAxisd(config.tilt_x_mrad * mr, Vec3::UnitX()) *
               Eigen::AngleAxisd(config.tilt_y_mrad * mr, Vec3::UnitY()) *
               Eigen::AngleAxisd(config.roll_mrad * mr, Vec3::UnitZ()))
                  .toRotationMatrix();
  origin_ = Vec3(config.offset_x_mm, config.offset_y_mm, 0.0);
  const double z_near = config.camera_to_tube_mm;
  const double z_far = config.camera_to_tube_mm + config.length_mm;
  const double z_mid = 0.5 * (z_near + z_far);
  for (int m = 0; m < 4; ++m) {
    const MirrorError& e = config.mirrors[size_t(m)];
    const Vec3 n_tw = Eigen::AngleAxisd(e.twist_mrad * mr, Vec3::UnitZ()) * kNominalNormal[m];
    const double p = e.pitch_mrad * mr;
    const Vec3 n_tube = (std::cos(p) * n_tw + std::sin(p) * Vec3::UnitZ()).normalized();
    const Vec3 pivot_tube = (0.5 * config.inner_mm + e.offset_mm) * n_tw + z_mid * Vec3::UnitZ();
    Plane pl;
    pl.n = rotation_ * n_tube;
    pl.d = pl.n.dot(rotation_ * pivot_tube + origin_);
    mirrors_[size_t(m)] = pl;
  }
  const Vec3 a = axisDir();
  near_.n = a;
  near_.d = a.dot(rotation_ * Vec3(0, 0, z_near) + origin_);
  far_.n = a;
  far_.d = a.dot(rotation_ * Vec3(0, 0, z_far) + origin_);
}

bool MirrorTube::insideSection(const Vec3& x, double eps) const {
  for (const Plane& p : mirrors_) {
    if (p.signedDistance(x) > -eps) return false;
  }
  return true;
}

double MirrorTube::sectionMargin(const Vec3& x) const {
  double margin = std::numeric_limits<double>::infinity();
  for (const Plane& p : mirrors_) margin = std::min(margin, -p.signedDistance(x));
  return margin;
}

TubePath MirrorTube::trace(const Vec3& origin, const Vec3& dir, int max_bounces) const {
  TubePath path;
  path.point = origin;
  path.dir = dir;
  if (!config_.present) {
    path.entered = path.exited = true;
    return path;
  }
  const double an = near_.n.dot(dir);
  if (!(an > 0.0)) return path;
  double t = std::max(0.0, (near_.d - near_.n.dot(origin)) / an);
  Vec3 q = origin + t * dir;
  path.point = q;
  path.length = t;
  if (!insideSection(q)) return path;  // the tube's front rim (or outside the tube)
  path.entered = true;
  Vec3 d = dir;
  int last = -1;
  for (;;) {
    // The nearest plane ahead, compared as fractions num/den (den > 0) by cross-multiplying: one division
    // for the plane chosen instead of one per plane (the tube is ~9 % of a wound shot's instructions).
    const double ad = far_.n.dot(d);
    double best_num = 1.0, best_den = 0.0;  // +inf
    int hit = -1;
    for (int m = 0; m < 4; ++m) {
      if (m == last) continue;  // just reflected off it: moving away
      const Plane& p = mirrors_[size_t(m)];
      const double nd = p.n.dot(d);
      if (nd <= 0.0) continue;
      const double num = p.d - p.n.dot(q);
      if (hit < 0 || num * best_den < best_num * nd) {
        best_num = num;
        best_den = nd;
        hit = m;
      }
    }
    const double far_num = far_.d - far_.n.dot(q);
    if (ad > 0.0 && (hit < 0 || far_num * best_den <= best_num * ad)) {
      const double t_far = far_num / ad;
      q += t_far * d;
      path.length += t_far;
      path.point = q;
      path.dir = d;
      path.exited = true;
      return path;
    }
    if (hit < 0) return path;  // travelling backwards inside the tube: cannot happen in the FOV
    if (path.bounces >= max_bounces) {
      path.point = q;
      path.dir = d;
      return path;  // would need more bounces than allowed: treated as lost (dark)
    }
    const double t_mirror = std::max(best_num / best_den, 0.0);
    q += t_mirror * d;
    path.length += t_mirror;
    const Plane& p = mirrors_[size_t(hit)];
    d = p.reflectDir(d);
    path.mirror[size_t(path.bounces)] = int8_t(hit);
    ++path.bounces;
    last = hit;
  }
}

void MirrorTube::viewTransform(const int8_t* mirrors, int count, Mat3* m, Vec3* t) const {
  // Camera → m[0] → … → m[count-1] → P: the image is R_{m0}(R_{m1}(…(P))), i.e. apply the last mirror first.
  Mat3 mm = Mat3::Identity();
  Vec3 tt = Vec3::Zero();
  for (int i = count - 1; i >= 0; --i) {
    const Plane& p = mirrors_[size_t(mirrors[i])];
    const Mat3 h = Mat3::Identity() - 2.0 * p.n * p.n.transpose();
    // R(X) = h X + 2 d n applied after the current map X ↦ mm X + tt.
    mm = h * mm;
    tt = h * tt + 2.0 * p.d * p.n;
  }
  *m = mm;
  *t = tt;
}

uint8_t viewIdOf(const TubePath& path) {
  if (!path.exited) return kNoView;
  if (path.bounces == 0) return 0;
  if (path.bounces == 1) return uint8_t(1 + path.mirror[0]);
  if (path.bounces == 2) return uint8_t(5 + 4 * path.mirror[0] + path.mirror[1]);
  // ≥ 3 bounces are not numbered. With the default rig about 1.5 % of the sensor (extreme corners and the
  // left/right edges, docs/sim-rig.md §1.5) needs a third bounce: with max_bounces = 2 trace() marks those
  // rays lost (dark), with max_bounces ≥ 3 they reach the scene but still get kNoView.
  return kNoView;
}

bool viewMirrors(int view_id, int8_t mirrors[2], int* count) {
  if (view_id == 0) {
    *count = 0;
    return true;
  }
  if (view_id >= 1 && view_id <= 4) {
    *count = 1;
    mirrors[0] = int8_t(view_id - 1);
    return true;
  }
  if (view_id >= 5 && view_id < 21) {
    const int m1 = (view_id - 5) / 4, m2 = (view_id - 5) % 4;
    if (m1 == m2) return false;
    *count = 2;
    mirrors[0] = int8_t(m1);
    mirrors[1] = int8_t(m2);
    return true;
  }
  return false;
}

std::string viewName(int view_id) {
  int8_t m[2];
  int n = 0;
  if (!viewMirrors(view_id, m, &n)) return "none";
  if (n == 0) return "centre";
  if (n == 1) return kMirrorNames[m[0]];
  return std::string(kMirrorNames[m[0]]) + "+" + kMirrorNames[m[1]];
}

}  // namespace mvhsi::sim
