// SPDX-License-Identifier: Apache-2.0
// The rig calibration's problem — the shots, their corner observations and the current estimate — and the
// back end that calibrateRig and calibrateRigFromCorners share: start values, orientation of symmetric
// boards, the robust adjustment, and the reports and pair geometry of the result. Internal to mvhsi_views.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/calib/board.h"
#include "core/views/rig_adjustment.h"
#include "core/views/rig_calibration.h"

namespace mvhsi::views::detail {

struct RigProblem {
  RigProblem(const calib::BoardSpec& board, const RigCalibrationOptions& options, cv::Size image_size,
             std::vector<std::string> shot_names)
      : board(board), options(options), image_size(image_size), names(std::move(shot_names)) {}

  // A corner of the board found in a rig shot (full-sensor pixel).
  void addCorner(int shot, int view, int id, const cv::Point2d& px, const std::string& method,
                 bool ambiguous = false) {
    obs.push_back({.shot = shot,
                   .view = view,
                   .id = id,
                   .px = px,
                   .object = board.objectPoint(id),
                   .method = method,
                   .ambiguous = ambiguous});
  }
  // Active observations of one view of one shot.
  int count(int shot, int view) const;
  int shotCount() const { return static_cast<int>(names.size()); }
  bool shotUsed(int s) const { return free.shots[static_cast<size_t>(s)]; }

  const calib::BoardSpec& board;
  const RigCalibrationOptions& options;
  cv::Size image_size;
  std::vector<std::string> names;  // rig shots first, then the lens (mono) views
  std::vector<CornerObs> obs;
  AdjustmentState state;
  FreeParts free;  // shots with a centre pose, mirrors with corners
  std::vector<ShotReport> reports;
  int rig_shots = 0;  // names[0..rig_shots) are rig shots, the rest lens views
};

// What the last adjustment left: its iterations so far and the covariance of the free parameters.
struct AdjustmentResult {
  int iterations = 0;
  Eigen::MatrixXd covariance;
  std::vector<int> free_index;  // column of each parameter in `covariance`, −1 when fixed
};

double medianOf(std::vector<double> v);

// The mono calibration's views join as extra shots seen only by the (bare) camera.
void addLensViews(RigProblem& P);
// Intrinsics (if not given), centre poses and nominal mirrors.
Status initialise(RigProblem& P);
// Mirror start values from whole boards seen in a mirror view (their pose against the centre view's);
// boards whose orientation is still ambiguous are left out. Mirrors without such a board keep their value.
void initialiseMirrors(RigProblem& P);
// A whole board whose pattern is symmetric under 180° may be labelled either way round in a mirror view;
// the way that lies where the centre pose and the current mirror put the board wins.
void resolveOrientations(RigProblem& P);
// Every board corner's pixel in one view of one shot, from the current estimate (−1e6 behind the camera).
std::vector<cv::Point2d> predictFull(const RigProblem& P, int shot, int view);
// The robust adjustment: solve, drop gross outliers, solve again, then the covariance.
void adjust(RigProblem& P, AdjustmentResult* result);
// Reports, pair geometry and the paper-style cross-check; fills `out` except for the tube, layout, volume.
void finish(RigProblem& P, const AdjustmentResult& result, RigCalibration* out);
// The tube's far end (given, from the image edges, or assumed), the working volume and the view layout.
void defaultTubeAndVolume(const RigProblem& P, const std::vector<cv::Mat>* images, RigCalibration* out);
// FailedPrecondition naming the first pair with too few shots.
Status checkPairs(const RigCalibration& out, const RigCalibrationOptions& options);

}  // namespace mvhsi::views::detail
