// SPDX-License-Identifier: Apache-2.0
#include "core/views/rig_adjustment.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>

namespace mvhsi::views::detail {

using calib::CameraModel;
using calib::MirrorPlane;

Intrinsics intrinsicsOf(const CameraModel& c) {
  return {c.fx(), c.fy(), c.cx(), c.cy(), c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]};
}

CameraModel cameraOf(const Intrinsics& p, cv::Size size) {
  CameraModel c;
  c.image_size = size;
  c.K = cv::Matx33d(p[0], 0, p[2], 0, p[1], p[3], 0, 0, 1);
  c.dist = {p[4], p[5], p[6], p[7], p[8]};
  return c;
}

Projection project(const Intrinsics& p, const cv::Vec3d& X) {
  Projection o;
  if (!(X[2] > 1e-6)) return o;
  o.x = X[0] / X[2];
  o.y = X[1] / X[2];
  o.r2 = o.x * o.x + o.y * o.y;
  const double radial = 1 + o.r2 * (p[4] + o.r2 * (p[5] + o.r2 * p[8]));
  o.xd = o.x * radial + 2 * p[6] * o.x * o.y + p[7] * (o.r2 + 2 * o.x * o.x);
  o.yd = o.y * radial + p[6] * (o.r2 + 2 * o.y * o.y) + 2 * p[7] * o.x * o.y;
  o.u = p[0] * o.xd + p[2];
  o.v = p[1] * o.yd + p[3];
  o.ok = true;
  return o;
}

MirrorPlane planeOf(const cv::Vec3d& m) {
  return {cv::Vec3d(std::sin(m[0]) * std::cos(m[1]), std::sin(m[0]) * std::sin(m[1]), std::cos(m[0])), m[2]};
}

cv::Vec3d paramsOf(const MirrorPlane& p) {
  const cv::Vec3d n = p.normal / cv::norm(p.normal);
  return {std::acos(std::clamp(n[2], -1.0, 1.0)), std::atan2(n[1], n[0]), p.distance_mm};
}

cv::Vec3d boardToCamera(const cv::Matx33d& R, const cv::Vec3d& t, const MirrorPlane* m,
                        const cv::Point3f& P) {
  cv::Vec3d X = R * cv::Vec3d(P.x, P.y, P.z) + t;
  if (m) X -= 2.0 * (m->normal.dot(X) - m->distance_mm) * m->normal;
  return X;
}

cv::Matx33d rodrigues(const cv::Vec3d& r) {
  cv::Matx33d R;
  cv::Rodrigues(r, R);
  return R;
}

namespace {

double rho(double s, double delta) { return s <= delta ? 0.5 * s * s : delta * (s - 0.5 * delta); }

constexpr double kPoseStep[6] = {1e-7, 1e-7, 1e-7, 1e-5, 1e-5, 1e-5};
constexpr double kMirrorStep[3] = {1e-7, 1e-7, 1e-5};

// A shot's pose and its ± central-difference neighbours in each of the six pose parameters.
struct ShotLinearisation {
  cv::Matx33d R;
  std::array<cv::Matx33d, 12> Rp;
  std::array<cv::Vec3d, 12> tp;
};

ShotLinearisation shotLinearisation(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  ShotLinearisation L;
  L.R = rodrigues(rvec);
  for (int k = 0; k < 6; ++k)
    for (int sign = 0; sign < 2; ++sign) {
      cv::Vec3d r = rvec, t = tvec;
      const double h = (sign ? -1 : 1) * kPoseStep[k];
      if (k < 3)
        r[k] += h;
      else
        t[k - 3] += h;
      L.Rp[static_cast<size_t>(2 * k + sign)] = rodrigues(r);
      L.tp[static_cast<size_t>(2 * k + sign)] = t;
    }
  return L;
}

// d(u, v)/d(intrinsics) of one projection, analytically.
void intrinsicJacobian(const Intrinsics& p, const Projection& pr, cv::Vec2d d_intr[kIntrinsicCount]) {
  const double x = pr.x, y = pr.y, r2 = pr.r2;
  d_intr[0] = {pr.xd, 0};
  d_intr[1] = {0, pr.yd};
  d_intr[2] = {1, 0};
  d_intr[3] = {0, 1};
  d_intr[4] = {p[0] * x * r2, p[1] * y * r2};
  d_intr[5] = {p[0] * x * r2 * r2, p[1] * y * r2 * r2};
  d_intr[6] = {p[0] * 2 * x * y, p[1] * (r2 + 2 * y * y)};
  d_intr[7] = {p[0] * (r2 + 2 * x * x), p[1] * 2 * x * y};
  d_intr[8] = {p[0] * x * r2 * r2 * r2, p[1] * y * r2 * r2 * r2};
}

}  // namespace

bool Adjustment::isFree(int col, const FreeParts& free) const {
  if (col < kIntrinsicCount) return free_intr_;
  if (col < kIntrinsicCount + 6 * shots_) return free.shots[static_cast<size_t>((col - kIntrinsicCount) / 6)];
  return free.mirrors[static_cast<size_t>((col - kIntrinsicCount - 6 * shots_) / 3)];
}

cv::Vec2d Adjustment::residual(const AdjustmentState& st, const CornerObs& o, const cv::Matx33d& R,
                               const cv::Vec3d& t, const MirrorPlane* m) const {
  const Projection p = project(st.intr, boardToCamera(R, t, m, o.object));
  if (!p.ok) return {1e3, 1e3};
  return {p.u - o.px.x, p.v - o.px.y};
}

double Adjustment::cost(const AdjustmentState& st) const {
  std::vector<cv::Matx33d> R(static_cast<size_t>(shots_));
  for (int s = 0; s < shots_; ++s) R[static_cast<size_t>(s)] = rodrigues(st.rvec[static_cast<size_t>(s)]);
  std::array<MirrorPlane, 4> planes;
  for (int m = 0; m < 4; ++m) planes[static_cast<size_t>(m)] = planeOf(st.mirror[static_cast<size_t>(m)]);
  double c = 0;
  for (const auto& o : obs_) {
    if (!o.active) continue;
    const cv::Vec2d r = residual(st, o, R[static_cast<size_t>(o.shot)], st.tvec[static_cast<size_t>(o.shot)],
                                 o.view ? &planes[static_cast<size_t>(o.view - 1)] : nullptr);
    c += rho(cv::norm(r), huber_);
  }
  return c;
}

void Adjustment::linearise(const AdjustmentState& st, const std::vector<int>& free_index, Eigen::MatrixXd* A,
                           Eigen::VectorXd* g) const {
  A->setZero();
  g->setZero();
  std::vector<ShotLinearisation> sl(static_cast<size_t>(shots_));
  for (int s = 0; s < shots_; ++s)
    sl[static_cast<size_t>(s)] =
        shotLinearisation(st.rvec[static_cast<size_t>(s)], st.tvec[static_cast<size_t>(s)]);
  std::array<MirrorPlane, 4> planes;
  std::array<std::array<MirrorPlane, 6>, 4> planes_p;
  for (int m = 0; m < 4; ++m) {
    planes[static_cast<size_t>(m)] = planeOf(st.mirror[static_cast<size_t>(m)]);
    for (int k = 0; k < 3; ++k)
      for (int sign = 0; sign < 2; ++sign) {
        cv::Vec3d q = st.mirror[static_cast<size_t>(m)];
        q[k] += (sign ? -1 : 1) * kMirrorStep[k];
        planes_p[static_cast<size_t>(m)][static_cast<size_t>(2 * k + sign)] = planeOf(q);
      }
  }
  std::vector<int> cols;
  std::vector<cv::Vec2d> J;
  for (const auto& o : obs_) {
    if (!o.active) continue;
    const auto& L = sl[static_cast<size_t>(o.shot)];
    const cv::Vec3d& t = st.tvec[static_cast<size_t>(o.shot)];
    const MirrorPlane* m = o.view ? &planes[static_cast<size_t>(o.view - 1)] : nullptr;
    const Projection pr = project(st.intr, boardToCamera(L.R, t, m, o.object));
    if (!pr.ok) continue;
    const cv::Vec2d r(pr.u - o.px.x, pr.v - o.px.y);
    const double s = cv::norm(r);
    const double w = s <= huber_ ? 1.0 : huber_ / s;
    cols.clear();
    J.clear();
    cv::Vec2d d_intr[kIntrinsicCount];
    intrinsicJacobian(st.intr, pr, d_intr);
    for (int k = 0; k < kIntrinsicCount; ++k)
      if (free_index[static_cast<size_t>(k)] >= 0)
        cols.push_back(free_index[static_cast<size_t>(k)]), J.push_back(d_intr[k]);
    for (int k = 0; k < 6; ++k) {
      const int c = free_index[static_cast<size_t>(poseCol(o.shot) + k)];
      if (c < 0) continue;
      const cv::Vec2d a =
          residual(st, o, L.Rp[static_cast<size_t>(2 * k)], L.tp[static_cast<size_t>(2 * k)], m);
      const cv::Vec2d b =
          residual(st, o, L.Rp[static_cast<size_t>(2 * k + 1)], L.tp[static_cast<size_t>(2 * k + 1)], m);
      cols.push_back(c);
      J.push_back((a - b) / (2 * kPoseStep[k]));
    }
    if (o.view) {
      for (int k = 0; k < 3; ++k) {
        const int c = free_index[static_cast<size_t>(mirrorCol(o.view - 1) + k)];
        if (c < 0) continue;
        const auto& pp = planes_p[static_cast<size_t>(o.view - 1)];
        const cv::Vec2d a = residual(st, o, L.R, t, &pp[static_cast<size_t>(2 * k)]);
        const cv::Vec2d b = residual(st, o, L.R, t, &pp[static_cast<size_t>(2 * k + 1)]);
        cols.push_back(c);
        J.push_back((a - b) / (2 * kMirrorStep[k]));
      }
    }
    for (size_t i = 0; i < cols.size(); ++i) {
      (*g)(cols[i]) += w * J[i].dot(r);
      for (size_t j = 0; j < cols.size(); ++j) (*A)(cols[i], cols[j]) += w * J[i].dot(J[j]);
    }
  }
}

void Adjustment::step(AdjustmentState* st, const Eigen::VectorXd& delta,
                      const std::vector<int>& free_index) const {
  for (int k = 0; k < kIntrinsicCount; ++k)
    if (free_index[static_cast<size_t>(k)] >= 0)
      st->intr[static_cast<size_t>(k)] += delta(free_index[static_cast<size_t>(k)]);
  for (int s = 0; s < shots_; ++s)
    for (int k = 0; k < 6; ++k) {
      const int c = free_index[static_cast<size_t>(poseCol(s) + k)];
      if (c < 0) continue;
      if (k < 3)
        st->rvec[static_cast<size_t>(s)][k] += delta(c);
      else
        st->tvec[static_cast<size_t>(s)][k - 3] += delta(c);
    }
  for (int m = 0; m < 4; ++m)
    for (int k = 0; k < 3; ++k) {
      const int c = free_index[static_cast<size_t>(mirrorCol(m) + k)];
      if (c >= 0) st->mirror[static_cast<size_t>(m)][k] += delta(c);
    }
}

int Adjustment::solve(AdjustmentState* st, const FreeParts& free, std::vector<int>* free_index_out,
                      Eigen::MatrixXd* covariance) const {
  std::vector<int> free_index(static_cast<size_t>(paramCount()), -1);
  int nf = 0;
  for (int c = 0; c < paramCount(); ++c)
    if (isFree(c, free)) free_index[static_cast<size_t>(c)] = nf++;
  Eigen::MatrixXd A(nf, nf);
  Eigen::VectorXd g(nf);
  double cost_now = cost(*st);
  double lambda = 1e-3;
  int it = 0;
  for (; it < 100; ++it) {
    linearise(*st, free_index, &A, &g);
    bool accepted = false;
    for (int tries = 0; tries < 12 && !accepted; ++tries) {
      Eigen::MatrixXd Ad = A;
      for (int i = 0; i < nf; ++i) Ad(i, i) += lambda * std::max(A(i, i), 1e-12);
      const Eigen::VectorXd delta = Ad.ldlt().solve(-g);
      AdjustmentState trial = *st;
      step(&trial, delta, free_index);
      const double c = cost(trial);
      if (c < cost_now) {
        const double rel = (cost_now - c) / std::max(cost_now, 1e-300);
        *st = trial;
        cost_now = c;
        lambda = std::max(lambda / 10, 1e-12);
        accepted = true;
        if (rel < 1e-12) it = 1000;
      } else {
        lambda *= 10;
      }
    }
    if (!accepted || it >= 1000) break;
  }
  if (covariance) {
    linearise(*st, free_index, &A, &g);
    int n_res = 0;
    for (const auto& o : obs_) n_res += o.active ? 2 : 0;
    const double sigma2 = 2 * cost_now / std::max(1, n_res - nf);
    *covariance = A.ldlt().solve(Eigen::MatrixXd::Identity(nf, nf)) * sigma2;
  }
  if (free_index_out) *free_index_out = free_index;
  return std::min(it, 100);
}

}  // namespace mvhsi::views::detail
