// SPDX-License-Identifier: Apache-2.0
// Errors of reconstructed corners and dense surfaces against the simulated rig's analytic truth, shared by
// the 3-D acceptance tests (tests/core/recon/sim_acceptance_test.cpp) and the realism report
// (bench/recon/recon_realism.cpp), so both measure the same thing the same way.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/metrology/corners.h"
#include "core/recon/point_cloud.h"
#include "core/views/rig.h"
#include "tests/core/support/sim_support.h"

namespace mvhsi::testing {

cv::Point3d point3(const nlohmann::json& a);

struct CornerErrors {
  double mean_mm = 0, max_mm = 0, mean_dz_mm = 0;
  int n = 0;
};

// Each triangulated corner against its true position (the centre view's labelling can differ from the
// scene's by the board's symmetry, so the nearest true corner: 4 mm apart, errors are hundredths).
CornerErrors cornerErrors(const metrology::CornerMetrology& m, const nlohmann::json& shot_truth);
std::vector<cv::Point3d> pointsOf(const metrology::CornerMetrology& m);

// Dense surface vs the analytic truth over the object's part of the centre view.
struct SurfaceErrors {
  int region = 0;            // centre-view pixels showing the object (inside the rig's centre view)
  int valid = 0;             // of those, reconstructed
  int matched = 0;           // of those, matched (not filled)
  double coverage = 0;       // valid / region
  double rms_all_mm = 0;     // over every reconstructed pixel of the region
  double bias_mm = 0;        // mean signed error (positive = behind the surface)
  double rms_best95_mm = 0;  // RMS over the 95 % of the region with the smallest errors (missing = infinite)
  double p99_abs_mm = 0;
};

// signed_distance: mm from the true surface, positive behind it (seen from the camera).
SurfaceErrors surfaceErrors(const recon::PointCloud& cloud, const views::Rig& rig, const SimShot& shot,
                            int object_id, const std::function<double(const cv::Vec3d&)>& signed_distance);

// The signed distance to a board scene's true surface: its "plane" {n, d} or cylinder {axis_dir, axis_point,
// diameter_mm} (positive inside the cylinder / behind the plane).
std::function<double(const cv::Vec3d&)> trueSurfaceDistance(const nlohmann::json& shot_truth);

// The angle (degrees, 0…90) between the line of sight to a point of a board scene's true surface and the
// surface's normal there.
std::function<double(const cv::Vec3d&)> trueSurfaceSlopeDeg(const nlohmann::json& shot_truth);

}  // namespace mvhsi::testing
