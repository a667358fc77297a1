// SPDX-License-Identifier: Apache-2.0
#include "core/views/rig.h"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/calib/rectify.h"

namespace mvhsi::views {
namespace {

std::string_view flipName(calib::Flip f) {
  return f == calib::Flip::kHorizontal ? "horizontal" : f == calib::Flip::kVertical ? "vertical" : "none";
}

// View index a ray through the tube sees the scene through: 0 centre, 1..4 one bounce off that mirror,
// 255 otherwise (two bounces, or it crossed a mirror plane before the tube begins).
uint8_t traceView(const cv::Vec3d& ray, const std::array<calib::MirrorPlane, 4>& mirrors,
                  const TubeGeometry& tube) {
  cv::Vec3d o(0, 0, 0), dir = ray;
  int hits = 0, first = -1, last = -1;
  for (int bounce = 0; bounce < 3; ++bounce) {
    const double ad = tube.axis.dot(dir);
    const double t_far =
        ad > 1e-12 ? (tube.far_mm - tube.axis.dot(o)) / ad : std::numeric_limits<double>::infinity();
    double best = std::numeric_limits<double>::infinity();
    int m_best = -1;
    for (int m = 0; m < 4; ++m) {
      if (m == last) continue;
      const double nd = mirrors[static_cast<size_t>(m)].normal.dot(dir);
      if (nd <= 1e-12) continue;
      const double t =
          (mirrors[static_cast<size_t>(m)].distance_mm - mirrors[static_cast<size_t>(m)].normal.dot(o)) / nd;
      if (t > 1e-9 && t < best) best = t, m_best = m;
    }
    if (t_far <= best) {
      if (hits == 0) return 0;
      if (hits == 1) return static_cast<uint8_t>(first + 1);
      return 255;
    }
    if (m_best < 0) return 255;
    const cv::Vec3d p = o + best * dir;
    if (tube.axis.dot(p) < tube.near_mm) return 255;
    if (hits == 0) first = m_best;
    ++hits;
    last = m_best;
    o = p;
    dir = mirrors[static_cast<size_t>(m_best)].reflectDirection(dir);
  }
  return 255;
}

cv::Mat vecMat(const cv::Vec3d& v) { return cv::Mat(v).clone(); }

Status readVec3(const cv::FileNode& n, std::string_view what, cv::Vec3d* out) {
  cv::Mat m;
  MVHSI_RETURN_IF_ERROR(calib::readMatrix(n, what, &m));
  if (m.total() != 3) return absl::InvalidArgumentError(fmt::format("{} missing or not a 3-vector", what));
  m.convertTo(m, CV_64F);
  *out = cv::Vec3d(m.ptr<double>()[0], m.ptr<double>()[1], m.ptr<double>()[2]);
  return OkStatus();
}

}  // namespace

cv::Vec3d tubeAxis(const std::array<calib::MirrorPlane, 4>& m) {
  // Corner lines: left–top, top–right, right–bottom, bottom–left.
  const int pairs[4][2] = {{0, 2}, {2, 1}, {1, 3}, {3, 0}};
  cv::Vec3d sum(0, 0, 0);
  for (const auto& p : pairs) {
    cv::Vec3d d = m[static_cast<size_t>(p[0])].normal.cross(m[static_cast<size_t>(p[1])].normal);
    if (d[2] < 0) d = -d;
    const double n = cv::norm(d);
    if (n > 1e-9) sum += d / n;
  }
  const double n = cv::norm(sum);
  return n > 1e-9 ? sum / n : cv::Vec3d(0, 0, 1);
}

ViewLayout computeLayout(const calib::CameraModel& camera, const std::array<calib::MirrorPlane, 4>& mirrors,
                         const TubeGeometry& tube, int step_px, int margin_px) {
  ViewLayout layout;
  layout.image_size = camera.image_size;
  const int W = camera.image_size.width, H = camera.image_size.height;
  step_px = std::max(1, step_px);
  const int gw = (W + step_px - 1) / step_px, gh = (H + step_px - 1) / step_px;
  std::vector<cv::Point2d> px;
  px.reserve(static_cast<size_t>(gw) * gh);
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i)
      px.emplace_back(std::min(W - 1, i * step_px + step_px / 2), std::min(H - 1, j * step_px + step_px / 2));
  const auto rays = camera.normalise(px);
  cv::Mat small(gh, gw, CV_8U);
  cv::parallel_for_(cv::Range(0, gh), [&](const cv::Range& rows) {
    for (int j = rows.start; j < rows.end; ++j)
      for (int i = 0; i < gw; ++i) {
        const auto& n = rays[static_cast<size_t>(j * gw + i)];
        cv::Vec3d r(n.x, n.y, 1.0);
        small.at<uint8_t>(j, i) = traceView(r / cv::norm(r), mirrors, tube);
      }
  });
  cv::Mat full;
  cv::resize(small, full, camera.image_size, 0, 0, cv::INTER_NEAREST);
  layout.labels = cv::Mat(camera.image_size, CV_8U, cv::Scalar(255));
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * margin_px + 1, 2 * margin_px + 1));
  for (View v : kAllViews) {
    cv::Mat m = full == viewIndex(v);
    if (margin_px > 0) cv::erode(m, m, kernel);
    layout.labels.setTo(viewIndex(v), m);
    layout.roi[static_cast<size_t>(viewIndex(v))] = cv::boundingRect(m);
  }
  return layout;
}

Status writeRig(const std::filesystem::path& path, Rig* rig) {
  if (rig->identity.kind.empty()) rig->identity.kind = "rig";
  return calib::writeCalibrationFile(path, &rig->identity, [&](cv::FileStorage& fs) {
    calib::writeCameraModel(fs, rig->camera);
    fs << "rms_px" << rig->rms_px;
    fs << "tube"
       << "{"
       << "axis" << vecMat(rig->tube.axis) << "near_mm" << rig->tube.near_mm << "far_mm" << rig->tube.far_mm
       << "far_source" << rig->tube.far_source << "}";
    fs << "working_volume"
       << "{"
       << "z_min_mm" << rig->volume.z_min_mm << "z_max_mm" << rig->volume.z_max_mm << "}";
    fs << "views"
       << "[";
    for (View v : kAllViews) {
      const cv::Rect& r = rig->layout.roi[static_cast<size_t>(viewIndex(v))];
      fs << "{"
         << "name" << std::string(viewName(v)) << "roi" << std::vector<int>{r.x, r.y, r.width, r.height}
         << "flip" << std::string(flipName(viewFlip(v)));
      const calib::CameraModel cam = rig->viewCamera(v);
      fs << "camera_matrix" << cv::Mat(cam.K) << "distortion_coefficients" << cam.distMat();
      if (v != View::kCentre) {
        const auto& m = rig->mirror(v);
        const calib::PairPose pose = rig->pairPose(v);
        const calib::CameraModel centre = rig->viewCamera(View::kCentre);
        fs << "mirror"
           << "{"
           << "normal" << vecMat(m.normal) << "distance_mm" << m.distance_mm << "}";
        fs << "R" << cv::Mat(pose.R) << "T_mm" << vecMat(pose.T) << "baseline_mm" << rig->baselineMm(v);
        fs << "E" << cv::Mat(calib::essentialMatrix(pose)) << "F"
           << cv::Mat(calib::fundamentalMatrix(pose, centre.K, cam.K));
        const PairReport& p = rig->pairs[static_cast<size_t>(mirrorIndex(v))];
        fs << "calibration"
           << "{"
           << "shots_used" << p.shots_used << "partial_shots" << p.partial_shots << "corners" << p.corners
           << "rms_px" << p.rms_px << "epipolar_rms_px" << p.epipolar_rms_px << "note" << p.note << "shots"
           << p.shots;
        if (p.free_stereo_ok)
          fs << "free_stereo"
             << "{"
             << "rms_px" << p.free_rms_px << "baseline_mm" << p.free_baseline_mm << "reflection_residual_mrad"
             << p.free_reflection_residual_mrad << "}";
        fs << "}";
        if (rig->volume.z_max_mm > rig->volume.z_min_mm) {
          auto rect = calib::rectifyPair(centre, cam, pose, rig->volume.z_min_mm, rig->volume.z_max_mm);
          if (rect.ok()) {
            fs << "rectification"
               << "{"
               << "R_centre" << cv::Mat(rect->R_left) << "R_view" << cv::Mat(rect->R_right) << "P_centre"
               << cv::Mat(rect->projectionLeft()) << "P_view" << cv::Mat(rect->projectionRight()) << "size"
               << std::vector<int>{rect->size.width, rect->size.height} << "min_disparity"
               << rect->min_disparity << "num_disparities" << rect->num_disparities << "}";
          }
        }
      }
      fs << "}";
    }
    fs << "]";
  });
}

StatusOr<Rig> readRig(const std::filesystem::path& path) {
  Rig rig;
  auto id = calib::readCalibrationFile(path, "rig", false, [&](const cv::FileNode& root) -> Status {
    MVHSI_ASSIGN_OR_RETURN(rig.camera, calib::readCameraModel(root, "rig camera"));
    if (!root["rms_px"].empty()) root["rms_px"] >> rig.rms_px;
    const cv::FileNode tube = root["tube"];
    if (tube.empty()) return absl::InvalidArgumentError("tube section missing");
    MVHSI_RETURN_IF_ERROR(readVec3(tube["axis"], "tube.axis", &rig.tube.axis));
    tube["near_mm"] >> rig.tube.near_mm;
    tube["far_mm"] >> rig.tube.far_mm;
    tube["far_source"] >> rig.tube.far_source;
    if (!(rig.tube.far_mm > rig.tube.near_mm))
      return absl::InvalidArgumentError(
          fmt::format("tube: far_mm ({}) must exceed near_mm ({})", rig.tube.far_mm, rig.tube.near_mm));
    const cv::FileNode vol = root["working_volume"];
    vol["z_min_mm"] >> rig.volume.z_min_mm;
    vol["z_max_mm"] >> rig.volume.z_max_mm;
    const cv::FileNode views = root["views"];
    if (!views.isSeq()) return absl::InvalidArgumentError("views section missing");
    std::array<bool, 5> seen{};
    for (const auto& node : views) {
      std::string name;
      node["name"] >> name;
      MVHSI_ASSIGN_OR_RETURN(View v, parseView(name));
      std::vector<int> roi;
      node["roi"] >> roi;
      if (roi.size() != 4)
        return absl::InvalidArgumentError(fmt::format("view '{}': roi must be [x, y, w, h]", name));
      const cv::Rect r(roi[0], roi[1], roi[2], roi[3]);
      if (r.empty() || (r & cv::Rect(cv::Point(0, 0), rig.camera.image_size)) != r)
        return absl::InvalidArgumentError(fmt::format("view '{}': roi leaves the {}×{} image", name,
                                                      rig.camera.image_size.width,
                                                      rig.camera.image_size.height));
      rig.layout.roi[static_cast<size_t>(viewIndex(v))] = r;
      seen[static_cast<size_t>(viewIndex(v))] = true;
      if (v == View::kCentre) continue;
      auto& m = rig.mirrors[static_cast<size_t>(mirrorIndex(v))];
      const cv::FileNode mn = node["mirror"];
      MVHSI_RETURN_IF_ERROR(readVec3(mn["normal"], fmt::format("view '{}': mirror.normal", name), &m.normal));
      mn["distance_mm"] >> m.distance_mm;
      if (std::abs(cv::norm(m.normal) - 1.0) > 1e-6 || !(m.distance_mm > 0))
        return absl::InvalidArgumentError(
            fmt::format("view '{}': mirror normal must be a unit vector and distance_mm > 0", name));
      PairReport& p = rig.pairs[static_cast<size_t>(mirrorIndex(v))];
      p.view = v;
      const cv::FileNode c = node["calibration"];
      if (!c.empty()) {
        c["shots_used"] >> p.shots_used;
        c["partial_shots"] >> p.partial_shots;
        c["corners"] >> p.corners;
        c["rms_px"] >> p.rms_px;
        c["epipolar_rms_px"] >> p.epipolar_rms_px;
        c["note"] >> p.note;
        c["shots"] >> p.shots;
        const cv::FileNode f = c["free_stereo"];
        if (!f.empty()) {
          p.free_stereo_ok = true;
          f["rms_px"] >> p.free_rms_px;
          f["baseline_mm"] >> p.free_baseline_mm;
          f["reflection_residual_mrad"] >> p.free_reflection_residual_mrad;
        }
      }
    }
    for (View v : kAllViews)
      if (!seen[static_cast<size_t>(viewIndex(v))])
        return absl::InvalidArgumentError(fmt::format("view '{}' missing from the rig file", viewName(v)));
    return OkStatus();
  });
  if (!id.ok()) return id.status();
  rig.identity = *id;
  const ViewLayout computed = computeLayout(rig.camera, rig.mirrors, rig.tube);
  rig.layout.image_size = rig.camera.image_size;
  rig.layout.labels = computed.labels;
  return rig;
}

StatusOr<std::vector<std::filesystem::path>> writeRigCameraInfos(const std::filesystem::path& rig_path,
                                                                 const Rig& rig) {
  std::vector<std::filesystem::path> out;
  const calib::CameraModel centre = rig.viewCamera(View::kCentre);
  auto name = [&](View v) {
    return rig_path.parent_path() /
           fmt::format("{}_{}_camera_info.yaml", rig_path.stem().string(), viewName(v));
  };
  MVHSI_RETURN_IF_ERROR(calib::writeRosCameraInfo(name(View::kCentre), "centre", centre));
  out.push_back(name(View::kCentre));
  for (View v : kMirrorViews) {
    const calib::CameraModel cam = rig.viewCamera(v);
    const double z0 = rig.volume.z_max_mm > rig.volume.z_min_mm ? rig.volume.z_min_mm : rig.tube.far_mm;
    const double z1 = rig.volume.z_max_mm > rig.volume.z_min_mm ? rig.volume.z_max_mm : rig.tube.far_mm + 30;
    MVHSI_ASSIGN_OR_RETURN(auto rect, calib::rectifyPair(centre, cam, rig.pairPose(v), z0, z1));
    const cv::Matx34d P = rect.projectionRight();
    MVHSI_RETURN_IF_ERROR(calib::writeRosCameraInfo(name(v), viewName(v), cam, rect.R_right, &P));
    out.push_back(name(v));
  }
  return out;
}

}  // namespace mvhsi::views
