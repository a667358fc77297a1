// SPDX-License-Identifier: Apache-2.0
// The result of the rig calibration's adjustment as reports: residuals per shot and view, each real–virtual
// pair's geometry and epipolar error, the paper's free stereo calibration as a cross-check, and the
// mirrors' uncertainties.
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>

#include "core/views/rig_problem.h"

namespace mvhsi::views::detail {

using calib::CameraModel;
using calib::MirrorPlane;

namespace {

// Squared reprojection residuals, summed over all views, per view and per shot and view.
struct ResidualSums {
  double sum2 = 0;
  int n = 0;
  std::array<double, 5> view_sum2{};
  std::array<int, 5> view_n{};
  std::vector<std::array<double, 5>> shot_view_sum2;
};

ResidualSums residualSums(const RigProblem& P, const Rig& rig) {
  const Adjustment a(P.obs, P.shotCount(), false, P.options.huber_px);
  ResidualSums r;
  r.shot_view_sum2.resize(static_cast<size_t>(P.shotCount()));
  for (const auto& o : P.obs) {
    if (!o.active) continue;
    const MirrorPlane* plane = o.view ? &rig.mirrors[static_cast<size_t>(o.view - 1)] : nullptr;
    const cv::Vec2d res = a.residual(P.state, o, rodrigues(P.state.rvec[static_cast<size_t>(o.shot)]),
                                     P.state.tvec[static_cast<size_t>(o.shot)], plane);
    const double e2 = res.dot(res);
    r.sum2 += e2, ++r.n;
    r.view_sum2[static_cast<size_t>(o.view)] += e2, ++r.view_n[static_cast<size_t>(o.view)];
    r.shot_view_sum2[static_cast<size_t>(o.shot)][static_cast<size_t>(o.view)] += e2;
  }
  return r;
}

void fillShotReports(RigProblem& P, const ResidualSums& sums) {
  for (int s = 0; s < P.shotCount(); ++s) {
    auto& rep = P.reports[static_cast<size_t>(s)];
    rep.used = P.shotUsed(s);
    for (int v = 0; v < 5; ++v) {
      auto& vr = rep.views[static_cast<size_t>(v)];
      vr.corners = P.count(s, v);
      if (vr.corners == 0) vr.method = vr.method.empty() ? "none" : vr.method;
      vr.rms_px =
          vr.corners
              ? std::sqrt(sums.shot_view_sum2[static_cast<size_t>(s)][static_cast<size_t>(v)] / vr.corners)
              : 0;
    }
  }
}

// The corners a pair's two views share, shot by shot, in each view's own (cropped, flipped) coordinates.
struct PairCorners {
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> centre, mirror;
  double epi2 = 0;  // squared epipolar distances of the mirror-view corners (px²)
  int epi_n = 0;
};

// Also counts the pair's shots in `pr`.
PairCorners pairCorners(const RigProblem& P, const Rig& rig, const ViewLayout& nominal, int m,
                        PairReport* pr) {
  const View view = mirrorView(m);
  const CameraModel& full = rig.camera;
  const calib::PairPose pose = calib::virtualCameraPose(rig.mirrors[static_cast<size_t>(m)], viewFlip(view));
  const cv::Matx33d E = calib::essentialMatrix(pose);
  const cv::Matx33d F = calib::flipMatrix(viewFlip(view));
  PairCorners out;
  for (int s = 0; s < P.shotCount(); ++s) {
    if (!P.shotUsed(s) || P.count(s, m + 1) < P.options.min_corners) continue;
    ++pr->shots_used;
    pr->shots.push_back(P.names[static_cast<size_t>(s)]);
    const auto& rep = P.reports[static_cast<size_t>(s)].views[static_cast<size_t>(m + 1)];
    if (rep.method == "partial-sb" || rep.method == "predicted" || rep.corners < P.board.cornerCount())
      ++pr->partial_shots;
    std::map<int, cv::Point2d> centre, mirror;
    for (const auto& o : P.obs) {
      if (!o.active || o.shot != s) continue;
      if (o.view == 0) centre[o.id] = o.px;
      if (o.view == m + 1) mirror[o.id] = o.px;
    }
    std::vector<cv::Point2d> pc, pv;
    std::vector<cv::Point3f> ob;
    for (const auto& [id, p] : mirror) {
      auto it = centre.find(id);
      if (it == centre.end()) continue;
      pc.push_back(it->second);
      pv.push_back(p);
      ob.push_back(P.board.objectPoint(id));
    }
    if (pc.size() < 6) continue;
    const auto nc = full.normalise(pc);
    const auto nv = full.normalise(pv);  // rays of the mirrored real camera; flip → virtual camera
    std::vector<cv::Point2f> vc, vv;
    for (size_t k = 0; k < nc.size(); ++k) {
      const cv::Vec3d xc(nc[k].x, nc[k].y, 1);
      cv::Vec3d xv = F * cv::Vec3d(nv[k].x, nv[k].y, 1);
      const cv::Vec3d l = E * xc;  // epipolar line in the virtual camera's normalised image
      const double dist = std::abs(l.dot(xv)) / std::hypot(l[0], l[1]);
      out.epi2 += dist * dist * full.fx() * full.fx();
      ++out.epi_n;
      vc.emplace_back(calib::fullToView(pc[k], nominal.roi[0], calib::Flip::kNone));
      vv.emplace_back(calib::fullToView(pv[k], nominal.roi[static_cast<size_t>(m + 1)], viewFlip(view)));
    }
    out.obj.push_back(ob);
    out.centre.push_back(vc);
    out.mirror.push_back(vv);
  }
  return out;
}

// The paper's way, as a cross-check: OpenCV stereoCalibrate with the (flipped) intrinsics fixed.
void stereoCrossCheck(const CameraModel& full, const ViewLayout& nominal, View view, const PairCorners& pc,
                      PairReport* pr) {
  const CameraModel cc = views::viewCamera(full, nominal, View::kCentre);
  const CameraModel cv_ = views::viewCamera(full, nominal, view);
  cv::Mat R, T, Ess, Fun;
  try {
    cv::Mat K1 = cc.Kmat(), D1 = cc.distMat(), K2 = cv_.Kmat(), D2 = cv_.distMat();
    pr->free_rms_px = cv::stereoCalibrate(
        pc.obj, pc.centre, pc.mirror, K1, D1, K2, D2, cc.image_size, R, T, Ess, Fun, cv::CALIB_FIX_INTRINSIC,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12));
    calib::PairPose fp;
    fp.R = cv::Matx33d(R);
    fp.T = cv::Vec3d(T);
    pr->free_baseline_mm = cv::norm(fp.T);
    pr->free_reflection_residual_mrad =
        calib::mirrorFromPairPose(fp, viewFlip(view)).reflection_residual_mrad;
    // OpenCV starts stereoCalibrate from per-view poses; with few or partly visible boards it can end in a
    // wrong minimum, which its residual shows.
    pr->free_stereo_ok = pr->free_rms_px < 10 * std::max(pr->rms_px, 0.05);
    if (!pr->free_stereo_ok)
      pr->note += fmt::format("{}free stereo cross-check did not converge (RMS {:.1f} px)",
                              pr->note.empty() ? "" : "; ", pr->free_rms_px);
  } catch (const cv::Exception& e) {
    pr->free_stereo_ok = false;
    pr->note += fmt::format("{}free stereo cross-check failed: {}", pr->note.empty() ? "" : "; ", e.err);
  }
}

PairReport pairReport(const RigProblem& P, const Rig& rig, const ViewLayout& nominal,
                      const ResidualSums& sums, int m) {
  const View view = mirrorView(m);
  PairReport pr;
  pr.view = view;
  pr.corners = sums.view_n[static_cast<size_t>(m + 1)];
  pr.rms_px =
      sums.view_n[static_cast<size_t>(m + 1)]
          ? std::sqrt(sums.view_sum2[static_cast<size_t>(m + 1)] / sums.view_n[static_cast<size_t>(m + 1)])
          : 0;
  const PairCorners corners = pairCorners(P, rig, nominal, m, &pr);
  pr.epipolar_rms_px = corners.epi_n ? std::sqrt(corners.epi2 / corners.epi_n) : 0;
  if (pr.shots_used < P.options.min_shots_per_pair)
    pr.note = fmt::format("only {} usable shots (want {})", pr.shots_used, P.options.min_shots_per_pair);
  else if (pr.partial_shots > 0)
    pr.note =
        fmt::format("{} of {} shots with the board only partly visible", pr.partial_shots, pr.shots_used);
  if (corners.obj.size() >= 2) stereoCrossCheck(rig.camera, nominal, view, corners, &pr);
  return pr;
}

// 1-σ of mirror m's baseline and normal from the covariance of the free parameters.
MirrorUncertainty mirrorSigma(const RigProblem& P, const AdjustmentResult& result, int m) {
  auto sd = [&](int col) {
    const int f = result.free_index.empty() ? -1 : result.free_index[static_cast<size_t>(col)];
    return f >= 0 && f < result.covariance.rows() ? std::sqrt(std::max(0.0, result.covariance(f, f))) : 0.0;
  };
  const int c0 = kIntrinsicCount + 6 * P.shotCount() + 3 * m;
  const double theta = P.state.mirror[static_cast<size_t>(m)][0];
  MirrorUncertainty u;
  u.baseline_mm = 2 * sd(c0 + 2);
  u.normal_mrad = 1e3 * std::hypot(sd(c0), std::sin(theta) * sd(c0 + 1));
  return u;
}

}  // namespace

void finish(RigProblem& P, const AdjustmentResult& result, RigCalibration* out) {
  Rig& rig = out->rig;
  rig.camera = cameraOf(P.state.intr, P.image_size);
  for (int m = 0; m < 4; ++m)
    rig.mirrors[static_cast<size_t>(m)] = planeOf(P.state.mirror[static_cast<size_t>(m)]);
  const ResidualSums sums = residualSums(P, rig);
  rig.rms_px = sums.n ? std::sqrt(sums.sum2 / sums.n) : 0;
  fillShotReports(P, sums);
  out->shots.assign(P.reports.begin(), P.reports.begin() + P.rig_shots);
  out->iterations = result.iterations;
  const ViewLayout nominal = nominalLayout(P.image_size);
  for (int m = 0; m < 4; ++m) {
    rig.pairs[static_cast<size_t>(m)] = pairReport(P, rig, nominal, sums, m);
    out->sigma[static_cast<size_t>(m)] = mirrorSigma(P, result, m);
  }
}

}  // namespace mvhsi::views::detail
