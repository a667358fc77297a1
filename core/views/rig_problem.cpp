// SPDX-License-Identifier: Apache-2.0
#include "core/views/rig_problem.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>

namespace mvhsi::views::detail {

using calib::BoardSpec;
using calib::CameraModel;
using calib::MirrorPlane;

int RigProblem::count(int shot, int view) const {
  int n = 0;
  for (const auto& o : obs) n += (o.active && o.shot == shot && o.view == view) ? 1 : 0;
  return n;
}

double medianOf(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

namespace {

std::vector<cv::Point3f> objectPoints(const BoardSpec& b, const std::vector<int>& ids, bool mirrored) {
  std::vector<cv::Point3f> p;
  for (int id : ids) {
    cv::Point3f q = b.objectPoint(id);
    if (mirrored) q.x = -q.x;
    p.push_back(q);
  }
  return p;
}

// A mirror from one shot: the board's pose in the centre view and the pose of the mirrored board in the
// mirror view (full-sensor coordinates): R' = H R S, t' = H t + 2 d n.
std::optional<MirrorPlane> mirrorFromPoses(const cv::Matx33d& R, const cv::Vec3d& t, const cv::Matx33d& Rm,
                                           const cv::Vec3d& tm) {
  const cv::Matx33d S(-1, 0, 0, 0, 1, 0, 0, 0, 1);
  const cv::Matx33d H = Rm * S * R.t();
  Eigen::Matrix3d Hs;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Hs(r, c) = 0.5 * (H(r, c) + H(c, r));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Hs);
  if (es.eigenvalues()(0) > -0.9) return std::nullopt;  // not a reflection
  cv::Vec3d n(es.eigenvectors()(0, 0), es.eigenvectors()(1, 0), es.eigenvectors()(2, 0));
  n /= cv::norm(n);
  double d = 0.5 * n.dot(tm - H * t);
  if (d < 0) n = -n, d = -d;
  return MirrorPlane{n, d};
}

MirrorPlane nominalMirror(int m, double d) {
  static const cv::Vec3d kN[4] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}};
  return {kN[m], d};
}

// Corners of one view; a mirror view sees the board mirrored (x → −x), a proper rigid image of it.
void viewCorners(const RigProblem& P, int s, int v, std::vector<cv::Point3f>* obj,
                 std::vector<cv::Point2f>* px) {
  for (const auto& o : P.obs)
    if (o.active && o.shot == s && o.view == v) {
      obj->push_back(v ? cv::Point3f(-o.object.x, o.object.y, o.object.z) : o.object);
      px->emplace_back(float(o.px.x), float(o.px.y));
    }
}

// Every complete view is a view of the board by the same lens; mirror views see a mirrored board. Only a
// start value (the joint adjustment frees the intrinsics): a few views from every region of the sensor
// suffice, and calibrateCamera's dense solver grows with the cube of the view count.
StatusOr<Intrinsics> lensFromShots(const RigProblem& P) {
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  std::array<int, 5> taken{};
  for (int s = 0; s < P.shotCount(); ++s)
    for (int v = 0; v < 5; ++v) {
      if (taken[static_cast<size_t>(v)] >= 5) continue;
      std::vector<cv::Point3f> ob;
      std::vector<cv::Point2f> px;
      viewCorners(P, s, v, &ob, &px);
      if (static_cast<int>(ob.size()) < std::max(P.options.min_corners, P.board.cornerCount() / 2)) continue;
      obj.push_back(ob);
      img.push_back(px);
      ++taken[static_cast<size_t>(v)];
    }
  if (obj.size() < 4)
    return absl::FailedPreconditionError(fmt::format(
        "only {} views show enough of the board to estimate the lens; give --camera from `calibrate mono`",
        obj.size()));
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rv, tv;
  try {
    cv::calibrateCamera(obj, img, P.image_size, K, dist, rv, tv, 0,
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  } catch (const cv::Exception& e) {
    return absl::FailedPreconditionError(fmt::format("lens calibration from the shots failed: {}", e.err));
  }
  CameraModel c;
  c.image_size = P.image_size;
  c.K = cv::Matx33d(K);
  for (int k = 0; k < 5; ++k) c.dist[k] = dist.at<double>(k);
  return intrinsicsOf(c);
}

// Which mirrors have corners in a used shot, and views with too few corners dropped.
void updateUsage(RigProblem& P) {
  for (int m = 0; m < 4; ++m) {
    int n = 0;
    for (int s = 0; s < P.shotCount(); ++s) n += P.shotUsed(s) && P.count(s, m + 1) >= P.options.min_corners;
    P.free.mirrors[static_cast<size_t>(m)] = n > 0;
  }
  // Views with too few corners do not constrain anything reliably: drop them.
  for (auto& o : P.obs) {
    if (!P.shotUsed(o.shot))
      o.active = false;
    else if (o.active && P.count(o.shot, o.view) < P.options.min_corners)
      o.active = false;
  }
}

}  // namespace

void addLensViews(RigProblem& P) {
  P.rig_shots = P.shotCount();
  if (!P.options.refine_intrinsics) return;
  for (const auto& set : P.options.lens_views) {
    const int s = P.shotCount();
    P.names.push_back("lens:" + set.name);
    for (size_t k = 0; k < set.image.size() && k < set.object.size(); ++k)
      P.obs.push_back({.shot = s,
                       .view = 0,
                       .id = static_cast<int>(k),
                       .px = {set.image[k].x, set.image[k].y},
                       .object = set.object[k],
                       .method = "lens",
                       .source = CornerSource::kLensShot});
  }
}

Status initialise(RigProblem& P) {
  const int S = P.shotCount();
  P.free.shots.assign(static_cast<size_t>(S), false);
  P.state.rvec.assign(static_cast<size_t>(S), cv::Vec3d(0, 0, 0));
  P.state.tvec.assign(static_cast<size_t>(S), cv::Vec3d(0, 0, 1));
  P.reports.resize(static_cast<size_t>(S));
  for (int s = 0; s < S; ++s) P.reports[static_cast<size_t>(s)].name = P.names[static_cast<size_t>(s)];
  if (P.options.camera) {
    if (P.options.camera->image_size != P.image_size)
      return absl::InvalidArgumentError(
          fmt::format("the camera calibration is for {}×{} images but the shots are {}×{}",
                      P.options.camera->image_size.width, P.options.camera->image_size.height,
                      P.image_size.width, P.image_size.height));
    P.state.intr = intrinsicsOf(*P.options.camera);
  } else {
    MVHSI_ASSIGN_OR_RETURN(P.state.intr, lensFromShots(P));
  }
  const CameraModel cam = cameraOf(P.state.intr, P.image_size);
  for (int s = 0; s < S; ++s) {
    std::vector<cv::Point3f> ob;
    std::vector<cv::Point2f> px;
    viewCorners(P, s, 0, &ob, &px);
    if (static_cast<int>(ob.size()) < P.options.min_corners) {
      P.reports[static_cast<size_t>(s)].reason = "board not found in the centre view";
      continue;
    }
    cv::Vec3d r, t;
    try {
      cv::solvePnP(ob, px, cam.Kmat(), cam.distMat(), r, t);
    } catch (const cv::Exception&) {
      P.reports[static_cast<size_t>(s)].reason = "centre-view pose failed";
      continue;
    }
    P.state.rvec[static_cast<size_t>(s)] = r;
    P.state.tvec[static_cast<size_t>(s)] = t;
    P.free.shots[static_cast<size_t>(s)] = true;
  }
  for (int m = 0; m < 4; ++m)
    P.state.mirror[static_cast<size_t>(m)] = paramsOf(nominalMirror(m, P.options.nominal_mirror_distance_mm));
  return OkStatus();
}

void initialiseMirrors(RigProblem& P) {
  const CameraModel cam = cameraOf(P.state.intr, P.image_size);
  std::array<std::vector<MirrorPlane>, 4> estimates;
  for (int s = 0; s < P.shotCount(); ++s) {
    if (!P.shotUsed(s)) continue;
    const cv::Matx33d R = rodrigues(P.state.rvec[static_cast<size_t>(s)]);
    const cv::Vec3d t = P.state.tvec[static_cast<size_t>(s)];
    for (int m = 0; m < 4; ++m) {
      std::vector<int> mid;
      std::vector<cv::Point2f> mpx;
      bool ambiguous = false;
      for (const auto& o : P.obs)
        if (o.active && o.shot == s && o.view == m + 1) {
          mid.push_back(o.id);
          mpx.emplace_back(float(o.px.x), float(o.px.y));
          ambiguous |= o.ambiguous;
        }
      if (ambiguous ||
          static_cast<int>(mid.size()) < std::max(P.options.min_corners, P.board.cornerCount() / 2))
        continue;
      cv::Vec3d rm, tm;
      try {
        if (!cv::solvePnP(objectPoints(P.board, mid, true), mpx, cam.Kmat(), cam.distMat(), rm, tm)) continue;
      } catch (const cv::Exception&) {
        continue;
      }
      if (auto plane = mirrorFromPoses(R, t, rodrigues(rm), tm))
        estimates[static_cast<size_t>(m)].push_back(*plane);
    }
  }
  for (int m = 0; m < 4; ++m) {
    const MirrorPlane nominal = nominalMirror(m, P.options.nominal_mirror_distance_mm);
    const auto& e = estimates[static_cast<size_t>(m)];
    if (e.empty()) continue;
    std::vector<double> nx, ny, nz, d;
    for (const auto& q : e)
      nx.push_back(q.normal[0]), ny.push_back(q.normal[1]), nz.push_back(q.normal[2]),
          d.push_back(q.distance_mm);
    cv::Vec3d n(medianOf(nx), medianOf(ny), medianOf(nz));
    if (cv::norm(n) > 0.5 && n.dot(nominal.normal) > 0.9)
      P.state.mirror[static_cast<size_t>(m)] = paramsOf({n / cv::norm(n), medianOf(d)});
  }
}

// Each board is ~30 mm across, so the two candidate labellings differ by hundreds of pixels while a start
// mirror off by a few mrad moves the prediction by tens.
void resolveOrientations(RigProblem& P) {
  const int N = P.board.cornerCount();
  std::map<std::pair<int, int>, std::vector<size_t>> groups;
  for (size_t k = 0; k < P.obs.size(); ++k)
    if (P.obs[k].ambiguous && P.obs[k].active) groups[{P.obs[k].shot, P.obs[k].view}].push_back(k);
  for (const auto& [key, idx] : groups) {
    if (!P.shotUsed(key.first)) continue;
    const auto pred = predictFull(P, key.first, key.second);
    std::vector<double> same, flipped;
    for (size_t k : idx) {
      const auto& o = P.obs[k];
      same.push_back(cv::norm(pred[static_cast<size_t>(o.id)] - o.px));
      flipped.push_back(cv::norm(pred[static_cast<size_t>(N - 1 - o.id)] - o.px));
    }
    const double a = medianOf(same), b = medianOf(flipped);
    const bool flip = b < a;
    if (std::min(a, b) * 3 > std::max(a, b)) {
      for (size_t k : idx) P.obs[k].active = false;  // no clear winner: do not guess
      continue;
    }
    for (size_t k : idx) {
      if (flip) {
        P.obs[k].id = N - 1 - P.obs[k].id;
        P.obs[k].object = P.board.objectPoint(P.obs[k].id);
      }
      P.obs[k].ambiguous = false;
    }
  }
}

std::vector<cv::Point2d> predictFull(const RigProblem& P, int s, int view) {
  const cv::Matx33d R = rodrigues(P.state.rvec[static_cast<size_t>(s)]);
  const MirrorPlane plane = view ? planeOf(P.state.mirror[static_cast<size_t>(view - 1)]) : MirrorPlane{};
  std::vector<cv::Point2d> out;
  for (int id = 0; id < P.board.cornerCount(); ++id) {
    const Projection p =
        project(P.state.intr, boardToCamera(R, P.state.tvec[static_cast<size_t>(s)], view ? &plane : nullptr,
                                            P.board.objectPoint(id)));
    out.emplace_back(p.ok ? p.u : -1e6, p.ok ? p.v : -1e6);
  }
  return out;
}

void adjust(RigProblem& P, AdjustmentResult* result) {
  updateUsage(P);
  const Adjustment a(P.obs, P.shotCount(), P.options.refine_intrinsics || !P.options.camera,
                     P.options.huber_px);
  result->iterations += a.solve(&P.state, P.free, &result->free_index, nullptr);
  // Drop gross outliers (a slipped or mislabelled corner) and adjust again.
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::pair<size_t, double>> norms;
    for (size_t k = 0; k < P.obs.size(); ++k) {
      const auto& o = P.obs[k];
      if (!o.active) continue;
      const MirrorPlane plane =
          o.view ? planeOf(P.state.mirror[static_cast<size_t>(o.view - 1)]) : MirrorPlane{};
      const cv::Vec2d r = a.residual(P.state, o, rodrigues(P.state.rvec[static_cast<size_t>(o.shot)]),
                                     P.state.tvec[static_cast<size_t>(o.shot)], o.view ? &plane : nullptr);
      norms.emplace_back(k, cv::norm(r));
    }
    std::vector<double> v;
    for (const auto& n : norms) v.push_back(n.second);
    const double sigma = medianOf(v) / 1.1774;  // median of a 2-D Gaussian's radius
    const double limit = std::max(6.0 * sigma, 0.5);
    int dropped = 0;
    for (const auto& n : norms)
      if (n.second > limit) P.obs[n.first].active = false, ++dropped;
    if (!dropped) break;
    updateUsage(P);
    result->iterations += a.solve(&P.state, P.free, &result->free_index, nullptr);
  }
  a.solve(&P.state, P.free, &result->free_index, &result->covariance);
}

Status checkPairs(const RigCalibration& out, const RigCalibrationOptions& o) {
  for (const auto& p : out.rig.pairs)
    if (p.shots_used < o.min_shots_per_pair)
      return absl::FailedPreconditionError(fmt::format(
          "pair centre–{}: only {} shots show the board in the {} view (need {}); take shots with the board "
          "moved towards that mirror",
          viewName(p.view), p.shots_used, viewName(p.view), o.min_shots_per_pair));
  return OkStatus();
}

}  // namespace mvhsi::views::detail
