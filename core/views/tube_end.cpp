// SPDX-License-Identifier: Apache-2.0
// Where the mirror tube ends: given, found on the image edges of its far opening, or assumed from the boards'
// depth (the paper's protocol, section 4.3), within the bounds the corners allow.
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/views/rig_problem.h"

namespace mvhsi::views {

using calib::CameraModel;
using calib::MirrorPlane;

namespace {

// Summed gradient magnitude of the images at a quarter of their size.
cv::Mat edgeEnergy(const std::vector<cv::Mat>& images, int scale) {
  cv::Mat energy;
  for (const auto& im : images) {
    cv::Mat g = calib::toGray8(im), small, gx, gy, mag;
    cv::resize(g, small, cv::Size(), 1.0 / scale, 1.0 / scale, cv::INTER_AREA);
    small.convertTo(small, CV_32F);
    cv::GaussianBlur(small, small, cv::Size(3, 3), 0.8);
    cv::Sobel(small, gx, CV_32F, 1, 0);
    cv::Sobel(small, gy, CV_32F, 0, 1);
    cv::magnitude(gx, gy, mag);
    if (energy.empty())
      energy = mag;
    else
      energy += mag;
  }
  return energy;
}

// Mean edge energy along the four far edges of the tube if it ended at axial depth `far`.
double farEdgeScore(const cv::Mat& energy, int scale, const CameraModel& camera,
                    const std::array<MirrorPlane, 4>& mirrors, const cv::Vec3d& axis, double far) {
  const int corner_pairs[4][2] = {{0, 2}, {2, 1}, {1, 3}, {3, 0}};  // L–T, T–R, R–B, B–L
  auto corner = [&](int a, int b) {
    cv::Matx33d M;
    cv::Vec3d rhs;
    const auto& na = mirrors[static_cast<size_t>(a)].normal;
    const auto& nb = mirrors[static_cast<size_t>(b)].normal;
    for (int k = 0; k < 3; ++k) M(0, k) = na[k], M(1, k) = nb[k], M(2, k) = axis[k];
    rhs = {mirrors[static_cast<size_t>(a)].distance_mm, mirrors[static_cast<size_t>(b)].distance_mm, far};
    return cv::Vec3d(M.inv() * rhs);
  };
  std::vector<cv::Point3d> pts;
  for (int e = 0; e < 4; ++e) {
    const cv::Vec3d a = corner(corner_pairs[e][0], corner_pairs[e][1]);
    const cv::Vec3d b = corner(corner_pairs[(e + 1) % 4][0], corner_pairs[(e + 1) % 4][1]);
    for (int k = 0; k < 100; ++k) {
      const double t = 0.1 + 0.8 * k / 99.0;
      const cv::Vec3d p = a + t * (b - a);
      pts.emplace_back(p[0], p[1], p[2]);
    }
  }
  const auto px = camera.project(pts);
  double s = 0;
  int n = 0;
  for (const auto& p : px) {
    const cv::Point2f q(static_cast<float>((p.x + 0.5) / scale - 0.5),
                        static_cast<float>((p.y + 0.5) / scale - 0.5));
    if (q.x < 1 || q.y < 1 || q.x > energy.cols - 2 || q.y > energy.rows - 2) continue;
    cv::Mat patch;
    cv::getRectSubPix(energy, cv::Size(1, 1), q, patch);
    s += patch.at<float>(0, 0);
    ++n;
  }
  return n > 100 ? s / n : 0.0;
}

// Axial coordinate (a·X) where a ray from the camera centre first meets one of the mirror planes.
double firstMirrorHitAxial(const cv::Vec3d& ray, const std::array<MirrorPlane, 4>& mirrors,
                           const cv::Vec3d& axis, int only = -1) {
  double best = std::numeric_limits<double>::infinity(), axial = best;
  for (int m = 0; m < 4; ++m) {
    if (only >= 0 && m != only) continue;
    const double nd = mirrors[static_cast<size_t>(m)].normal.dot(ray);
    if (nd <= 1e-12) continue;
    const double t = mirrors[static_cast<size_t>(m)].distance_mm / nd;
    if (t < best) best = t, axial = axis.dot(ray * t);
  }
  return axial;
}

}  // namespace

StatusOr<double> detectTubeFarEnd(const std::vector<cv::Mat>& images, const CameraModel& camera,
                                  const std::array<MirrorPlane, 4>& mirrors, double z_lo, double z_hi) {
  if (images.empty() || !(z_hi > z_lo))
    return absl::InvalidArgumentError("tube end search: nothing to search");
  constexpr int kScale = 4;
  const cv::Mat energy = edgeEnergy(images, kScale);
  const cv::Vec3d axis = tubeAxis(mirrors);
  std::vector<double> zs, scores;
  for (double z = z_lo; z <= z_hi; z += 0.1)
    zs.push_back(z), scores.push_back(farEdgeScore(energy, kScale, camera, mirrors, axis, z));
  const size_t best = static_cast<size_t>(std::max_element(scores.begin(), scores.end()) - scores.begin());
  const double med = detail::medianOf(scores);
  if (!(scores[best] > 2.0 * med) || best == 0 || best + 1 == zs.size())
    return absl::NotFoundError("no clear tube-end edge in the images (give the tube's far end explicitly)");
  double z = zs[best];
  if (best > 0 && best + 1 < zs.size()) {
    const double a = scores[best - 1], b = scores[best], c = scores[best + 1];
    const double den = a - 2 * b + c;
    if (den < 0) z += 0.1 * 0.5 * (a - c) / den;
  }
  return z;
}

namespace detail {

// Every centre-view corner's ray must leave the tube before meeting a mirror (far ≤ its first hit) and
// every mirror-view corner's ray must meet its mirror inside the tube (far ≥ that hit). Within those bounds
// the image edges of the far opening decide if they are clear; otherwise the paper's protocol places the
// target ~10 mm beyond the tube (section 4.3).
void defaultTubeAndVolume(const RigProblem& P, const std::vector<cv::Mat>* images, RigCalibration* out) {
  Rig& rig = out->rig;
  rig.tube.axis = tubeAxis(rig.mirrors);
  const CameraModel cam = rig.camera;
  std::vector<cv::Point2d> px[5];
  for (const auto& o : P.obs)
    if (o.active && o.source == CornerSource::kRigShot && P.shotUsed(o.shot)) px[o.view].push_back(o.px);
  double lb = 0, ub = std::numeric_limits<double>::infinity();
  for (int v = 0; v < 5; ++v) {
    if (px[v].empty()) continue;
    for (const auto& n : cam.normalise(px[v])) {
      cv::Vec3d r(n.x, n.y, 1.0);
      r /= cv::norm(r);
      if (v == 0)
        ub = std::min(ub, firstMirrorHitAxial(r, rig.mirrors, rig.tube.axis));
      else
        lb = std::max(lb, firstMirrorHitAxial(r, rig.mirrors, rig.tube.axis, v - 1));
    }
  }
  std::vector<double> zs;
  double zmax = -1e18;
  for (int s = 0; s < P.rig_shots; ++s) {
    if (!P.shotUsed(s)) continue;
    const cv::Matx33d R = rodrigues(P.state.rvec[static_cast<size_t>(s)]);
    for (int id = 0; id < P.board.cornerCount(); ++id) {
      const cv::Vec3d X =
          boardToCamera(R, P.state.tvec[static_cast<size_t>(s)], nullptr, P.board.objectPoint(id));
      zs.push_back(X[2]);
      zmax = std::max(zmax, X[2]);
    }
  }
  const double z_med = zs.empty() ? 0 : medianOf(zs);
  const double prior = z_med - 10.0;
  if (P.options.tube_far_mm) {
    rig.tube.far_mm = *P.options.tube_far_mm;
    rig.tube.far_source = "given";
  } else {
    const double lo = std::max(lb + 0.5, prior - 15.0), hi = std::min(ub - 0.5, prior + 5.0);
    StatusOr<double> edge = absl::NotFoundError("no images");
    if (images && !images->empty() && hi > lo)
      edge = detectTubeFarEnd(*images, rig.camera, rig.mirrors, lo, hi);
    if (edge.ok()) {
      rig.tube.far_mm = *edge;
      rig.tube.far_source = "image edges";
    } else {
      rig.tube.far_mm = std::clamp(prior, std::min(lb + 0.5, ub - 0.5), std::max(lb + 0.5, ub - 0.5));
      rig.tube.far_source = fmt::format(
          "assumed 10 mm before the boards' median depth {:.1f} mm (paper section 4.3), within [{:.1f}, "
          "{:.1f}] allowed by the corners; measure it and pass the tube's far end if the rig differs",
          z_med, lb, ub);
    }
  }
  rig.tube.near_mm = P.options.tube_near_mm.value_or(0.0);
  if (P.options.volume) {
    rig.volume = *P.options.volume;
  } else {
    rig.volume.z_min_mm = rig.tube.far_mm;
    rig.volume.z_max_mm = zmax + 10.0;
  }
  rig.layout = computeLayout(rig.camera, rig.mirrors, rig.tube);
}

}  // namespace detail
}  // namespace mvhsi::views
