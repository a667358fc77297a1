// SPDX-License-Identifier: Apache-2.0
// The joint adjustment behind the rig calibration (rig_calibration.h): every board pose, the four mirror
// planes (3 parameters each: a mirror fixes its virtual camera completely) and optionally the intrinsics,
// fitted to all corners of all views at once by Levenberg–Marquardt with a Huber loss. Internal to
// mvhsi_views.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/calib/camera_model.h"
#include "core/calib/mirror.h"

namespace mvhsi::views::detail {

// Intrinsics as a flat array: fx fy cx cy k1 k2 p1 p2 k3.
using Intrinsics = std::array<double, 9>;
inline constexpr int kIntrinsicCount = 9;

Intrinsics intrinsicsOf(const calib::CameraModel& c);
calib::CameraModel cameraOf(const Intrinsics& p, cv::Size size);

struct Projection {
  double u = 0, v = 0;
  double x = 0, y = 0, r2 = 0, xd = 0, yd = 0;  // normalised, its r², distorted normalised
  bool ok = false;                              // in front of the camera
};

// The OpenCV (k1, k2, p1, p2, k3) model, written out so the adjustment can differentiate it.
Projection project(const Intrinsics& p, const cv::Vec3d& X);

// A mirror as (θ, φ, d): the normal's polar and azimuth angles and the plane's distance.
calib::MirrorPlane planeOf(const cv::Vec3d& m);
cv::Vec3d paramsOf(const calib::MirrorPlane& p);

// A board point in the camera frame (R·P + t), reflected in `mirror` when one is given.
cv::Vec3d boardToCamera(const cv::Matx33d& R, const cv::Vec3d& t, const calib::MirrorPlane* mirror,
                        const cv::Point3f& P);

cv::Matx33d rodrigues(const cv::Vec3d& r);

// Where a corner observation comes from: a rig shot (through the tube), or a shot of the mono calibration
// (full sensor, no tube) that joins the adjustment to pin the lens.
enum class CornerSource { kRigShot, kLensShot };

struct CornerObs {
  int shot = 0;
  int view = 0;  // 0 centre, 1..4 mirrors
  int id = 0;    // board corner index j·cols + i
  cv::Point2d px;
  cv::Point3f object;  // the corner on its board (mm)
  std::string method;
  bool active = true;      // used by the adjustment (dropped views and outliers are not)
  bool ambiguous = false;  // a whole board with a 180° symmetric pattern: orientation still to be resolved
  CornerSource source = CornerSource::kRigShot;
};

struct AdjustmentState {
  Intrinsics intr{};
  std::vector<cv::Vec3d> rvec, tvec;  // per shot
  std::array<cv::Vec3d, 4> mirror{};  // θ, φ, d
};

// Which shots and mirrors the adjustment may move (a shot without a centre pose, a mirror without corners,
// stays where it is).
struct FreeParts {
  std::vector<bool> shots;
  std::array<bool, 4> mirrors{};
};

class Adjustment {
 public:
  Adjustment(const std::vector<CornerObs>& obs, int shots, bool free_intrinsics, double huber_px)
      : obs_(obs), shots_(shots), free_intr_(free_intrinsics), huber_(huber_px) {}

  int paramCount() const { return kIntrinsicCount + 6 * shots_ + 12; }
  int poseCol(int s) const { return kIntrinsicCount + 6 * s; }
  int mirrorCol(int m) const { return kIntrinsicCount + 6 * shots_ + 3 * m; }

  // Reprojection residual (px) of one observation for the given pose and mirror.
  cv::Vec2d residual(const AdjustmentState& st, const CornerObs& o, const cv::Matx33d& R, const cv::Vec3d& t,
                     const calib::MirrorPlane* m) const;

  // Levenberg–Marquardt; returns iterations. `covariance` (optional) gets (JᵀWJ)⁻¹·σ² over the free
  // parameters, `free_index_out` (optional) each parameter's column in it (−1: fixed).
  int solve(AdjustmentState* st, const FreeParts& free, std::vector<int>* free_index_out,
            Eigen::MatrixXd* covariance) const;

 private:
  bool isFree(int col, const FreeParts& free) const;
  double cost(const AdjustmentState& st) const;
  // One linearisation: normal equations over the free parameters (Huber-weighted).
  void linearise(const AdjustmentState& st, const std::vector<int>& free_index, Eigen::MatrixXd* A,
                 Eigen::VectorXd* g) const;
  void step(AdjustmentState* st, const Eigen::VectorXd& delta, const std::vector<int>& free_index) const;

  const std::vector<CornerObs>& obs_;
  int shots_;
  bool free_intr_;
  double huber_;
};

}  // namespace mvhsi::views::detail
