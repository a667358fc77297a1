// SPDX-License-Identifier: Apache-2.0
// How far a dense reconstruction's points are from the simulated target's true surface, split by how each
// point was obtained (matched by agreeing pairs, or filled), over the target's part of the centre view or any
// part of it (a slope bin). Shared by the weak-texture acceptance tests and bench/recon/recon_slope_report.
#pragma once

#include <array>
#include <functional>
#include <opencv2/core.hpp>
#include <vector>

#include "core/recon/point_cloud.h"
#include "core/views/rig.h"
#include "tests/core/support/sim_support.h"

namespace mvhsi::testing {

// The target's true surface on the cloud grid (the centre view).
struct TruthSurface {
  cv::Mat region;     // CV_8U, 255 where the centre-view pixel shows the target
  cv::Mat slope_deg;  // CV_32F, angle between the true normal and the line of sight (NaN outside the region)
  // Signed distance (mm, positive behind the true surface) of a point reconstructed at cloud pixel (u, v):
  // exact for the board scenes (their analytic plane or cylinder), to the tangent plane of the pixel's true
  // point elsewhere (the wound model).
  std::function<double(const cv::Vec3d& p, int u, int v)> distance;
};

// From a shot rendered with truth maps; the target is the shot truth's `object_id`.
TruthSurface truthSurface(const views::Rig& rig, const SimShot& shot);

struct ErrorSummary {
  int n = 0;
  double rms_mm = 0, p50_mm = 0, p90_mm = 0, p99_mm = 0, max_mm = 0;  // of |error|
  int over_0p1 = 0, over_0p5 = 0;                                     // points beyond 0.1 / 0.5 mm
};
ErrorSummary summarise(std::vector<double> abs_errors_mm);

struct ProvenanceErrors {
  int region = 0;                        // target pixels considered
  int matched = 0;                       // of those, matched (pairs ≥ 1)
  int filled = 0;                        // of those, filled
  ErrorSummary matched_err;              // over the matched points
  ErrorSummary filled_err;               // over the filled points
  std::array<ErrorSummary, 5> by_pairs;  // matched points by the number of agreeing pairs (index 1…4)
  double matchedShare() const { return region ? double(matched) / region : 0; }
  double filledShare() const { return region ? double(filled) / region : 0; }
};

// Over the truth's region, restricted to `select` (CV_8U on the cloud grid) when it is not empty.
ProvenanceErrors provenanceErrors(const recon::PointCloud& cloud, const TruthSurface& truth,
                                  const cv::Mat& select = {});

}  // namespace mvhsi::testing
