// SPDX-License-Identifier: Apache-2.0
#include "core/calib/stereo_calibration.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>

namespace mvhsi::calib {

StatusOr<StereoCalibration> calibrateStereoPairs(const std::vector<StereoPairImages>& pairs,
                                                 const BoardSpec& board,
                                                 const StereoCalibrationOptions& options) {
  if (pairs.empty()) return absl::InvalidArgumentError("stereo calibration: no image pairs given");
  const cv::Size lsize = pairs[0].left.image.size(), rsize = pairs[0].right.image.size();
  StereoCalibration out;
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> il, ir;
  std::vector<CalibrationImage> lefts, rights;
  for (const auto& p : pairs) {
    for (const auto* im : {&p.left, &p.right}) {
      if (im->image.empty())
        return absl::InvalidArgumentError(fmt::format("{}: image is empty or unreadable", im->name));
    }
    if (p.left.image.size() != lsize)
      return absl::InvalidArgumentError(fmt::format("{}: left image is {}×{} but {} is {}×{}", p.left.name,
                                                    p.left.image.cols, p.left.image.rows, pairs[0].left.name,
                                                    lsize.width, lsize.height));
    if (p.right.image.size() != rsize)
      return absl::InvalidArgumentError(fmt::format("{}: right image is {}×{} but {} is {}×{}", p.right.name,
                                                    p.right.image.cols, p.right.image.rows,
                                                    pairs[0].right.name, rsize.width, rsize.height));
    StereoPairReport rep;
    rep.left = p.left.name;
    rep.right = p.right.name;
    auto dl = detectChessboard(p.left.image, board, options.mono.detect);
    auto dr = detectChessboard(p.right.image, board, options.mono.detect);
    if (!dl || !dr) {
      rep.reason = fmt::format("no {}x{} chessboard found in {}", board.cols, board.rows,
                               !dl && !dr ? "either image"
                               : !dl      ? p.left.name
                                          : p.right.name);
    } else if (board.cols == board.rows) {
      rep.reason = "square board: corner order is ambiguous between the cameras (use COLS ≠ ROWS)";
    } else {
      if (!board.hasUniqueOrientation()) {
        // 180° ambiguity: two cameras looking the same way see the first-to-last corner diagonal the same
        // way.
        const cv::Point2f a = dl->corners.back() - dl->corners.front();
        const cv::Point2f b = dr->corners.back() - dr->corners.front();
        if (a.dot(b) < 0) std::reverse(dr->corners.begin(), dr->corners.end());
      }
      rep.used = true;
      std::vector<cv::Point3f> o;
      for (int id : dl->ids) o.push_back(board.objectPoint(id));
      obj.push_back(o);
      il.push_back(dl->corners);
      ir.push_back(dr->corners);
    }
    out.pairs.push_back(rep);
    lefts.push_back(p.left);
    rights.push_back(p.right);
  }
  if (obj.size() < 3) {
    std::string why;
    for (const auto& r : out.pairs)
      if (!r.used) why += fmt::format("; {}+{}: {}", r.left, r.right, r.reason);
    return absl::FailedPreconditionError(
        fmt::format("stereo calibration needs at least 3 pairs with the board in both images, got {}{}",
                    obj.size(), why));
  }
  if (options.left_camera) {
    out.left = *options.left_camera;
  } else {
    MVHSI_ASSIGN_OR_RETURN(auto m, calibrateMono(lefts, board, options.mono));
    out.left = m.camera;
  }
  if (options.right_camera) {
    out.right = *options.right_camera;
  } else {
    MVHSI_ASSIGN_OR_RETURN(auto m, calibrateMono(rights, board, options.mono));
    out.right = m.camera;
  }
  cv::Mat K1 = out.left.Kmat(), D1 = out.left.distMat(), K2 = out.right.Kmat(), D2 = out.right.distMat();
  cv::Mat R, T, E, F, R1, R2, P1, P2, Q;
  try {
    out.rms_px =
        cv::stereoCalibrate(obj, il, ir, K1, D1, K2, D2, lsize, R, T, E, F, cv::CALIB_FIX_INTRINSIC,
                            cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12));
    cv::stereoRectify(K1, D1, K2, D2, lsize, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY,
                      options.rectify_alpha);
  } catch (const cv::Exception& e) {
    return absl::FailedPreconditionError(fmt::format("stereo calibration failed: {}", e.err));
  }
  out.pose.R = cv::Matx33d(R);
  out.pose.T = cv::Vec3d(T);
  out.E = cv::Matx33d(E);
  out.F = cv::Matx33d(F);
  out.R1 = cv::Matx33d(R1);
  out.R2 = cv::Matx33d(R2);
  out.P1 = cv::Matx34d(P1);
  out.P2 = cv::Matx34d(P2);
  out.Q = cv::Matx44d(Q);
  out.baseline_mm = cv::norm(out.pose.T);
  // Epipolar error as in OpenCV's stereo_calib sample: undistorted points against the other image's lines.
  double e2 = 0;
  int n = 0;
  for (size_t i = 0; i < il.size(); ++i) {
    std::vector<cv::Point2f> ul, ur;
    cv::undistortPoints(il[i], ul, K1, D1, cv::noArray(), K1);
    cv::undistortPoints(ir[i], ur, K2, D2, cv::noArray(), K2);
    std::vector<cv::Vec3f> ll, lr;
    cv::computeCorrespondEpilines(ul, 1, F, ll);
    cv::computeCorrespondEpilines(ur, 2, F, lr);
    for (size_t k = 0; k < ul.size(); ++k) {
      const double a = ur[k].x * ll[k][0] + ur[k].y * ll[k][1] + ll[k][2];
      const double b = ul[k].x * lr[k][0] + ul[k].y * lr[k][1] + lr[k][2];
      e2 += a * a + b * b;
      n += 2;
    }
  }
  out.epipolar_rms_px = std::sqrt(e2 / std::max(1, n));
  return out;
}

Status writeStereoCalibration(const std::filesystem::path& path, StereoCalibration* cal) {
  if (cal->identity.kind.empty()) cal->identity.kind = "stereo_pair";
  return writeCalibrationFile(path, &cal->identity, [&](cv::FileStorage& fs) {
    fs << "left"
       << "{";
    writeCameraModel(fs, cal->left);
    fs << "}"
       << "right"
       << "{";
    writeCameraModel(fs, cal->right);
    fs << "}";
    fs << "R" << cv::Mat(cal->pose.R) << "T_mm" << cv::Mat(cal->pose.T) << "E" << cv::Mat(cal->E) << "F"
       << cv::Mat(cal->F);
    fs << "R1" << cv::Mat(cal->R1) << "R2" << cv::Mat(cal->R2) << "P1" << cv::Mat(cal->P1) << "P2"
       << cv::Mat(cal->P2) << "Q" << cv::Mat(cal->Q);
    fs << "rms_px" << cal->rms_px << "epipolar_rms_px" << cal->epipolar_rms_px << "baseline_mm"
       << cal->baseline_mm;
    fs << "pairs"
       << "[";
    for (const auto& p : cal->pairs) {
      fs << "{"
         << "left" << p.left << "right" << p.right << "used" << static_cast<int>(p.used);
      if (!p.used) fs << "reason" << p.reason;
      fs << "}";
    }
    fs << "]";
  });
}

StatusOr<StereoCalibration> readStereoCalibration(const std::filesystem::path& path) {
  StereoCalibration cal;
  auto id = readCalibrationFile(path, "stereo_pair", false, [&](const cv::FileNode& root) -> Status {
    MVHSI_ASSIGN_OR_RETURN(cal.left, readCameraModel(root["left"], "left camera"));
    MVHSI_ASSIGN_OR_RETURN(cal.right, readCameraModel(root["right"], "right camera"));
    cv::Mat R, T;
    MVHSI_RETURN_IF_ERROR(readMatrix(root["R"], "R", &R));
    MVHSI_RETURN_IF_ERROR(readMatrix(root["T_mm"], "T_mm", &T));
    if (R.rows != 3 || R.cols != 3 || T.total() != 3) return absl::InvalidArgumentError("R or T_mm missing");
    // The file says the element type (dt: f, i, u …); read as doubles only after converting, else a float or
    // integer T_mm is read past its end (found by fuzzing: tests/fuzz/corpus/calibration/regress-*).
    T.convertTo(T, CV_64F);
    cal.pose.R = cv::Matx33d(R);
    cal.pose.T = cv::Vec3d(T.ptr<double>()[0], T.ptr<double>()[1], T.ptr<double>()[2]);
    auto m33 = [&](const char* k, cv::Matx33d* out) -> Status {
      cv::Mat m;
      MVHSI_RETURN_IF_ERROR(readMatrix(root[k], k, &m));
      if (m.rows == 3 && m.cols == 3) *out = cv::Matx33d(m);
      return OkStatus();
    };
    MVHSI_RETURN_IF_ERROR(m33("E", &cal.E));
    MVHSI_RETURN_IF_ERROR(m33("F", &cal.F));
    MVHSI_RETURN_IF_ERROR(m33("R1", &cal.R1));
    MVHSI_RETURN_IF_ERROR(m33("R2", &cal.R2));
    cv::Mat p1, p2, q;
    MVHSI_RETURN_IF_ERROR(readMatrix(root["P1"], "P1", &p1));
    MVHSI_RETURN_IF_ERROR(readMatrix(root["P2"], "P2", &p2));
    MVHSI_RETURN_IF_ERROR(readMatrix(root["Q"], "Q", &q));
    if (p1.rows == 3 && p1.cols == 4) cal.P1 = cv::Matx34d(p1);
    if (p2.rows == 3 && p2.cols == 4) cal.P2 = cv::Matx34d(p2);
    if (q.rows == 4 && q.cols == 4) cal.Q = cv::Matx44d(q);
    root["rms_px"] >> cal.rms_px;
    root["epipolar_rms_px"] >> cal.epipolar_rms_px;
    root["baseline_mm"] >> cal.baseline_mm;
    return OkStatus();
  });
  if (!id.ok()) return id.status();
  cal.identity = *id;
  return cal;
}

}  // namespace mvhsi::calib
