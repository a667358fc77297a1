// SPDX-License-Identifier: Apache-2.0
// Filling of small holes in a fused cloud where the surface around them is smooth. A window matcher finds
// nothing where the surface has no texture at the noise level (the black squares of a printed chessboard:
// measured grain 0.37 DN against 0.7 DN noise in the simulated rig, NCC ≈ 0.2 at the true disparity), and
// scattered pixels fail the checks; a surface that is smooth across such a hole is known there from its
// surroundings. Each hole pixel gets the depth of a quadratic surface (inverse depth as a quadratic in
// the pixel coordinates: exact for a plane, within 1e-3 mm for a Ø 58 mm cylinder over a 6 mm window)
// fitted to the matched pixels around it — only if
//   * matched pixels surround it: each of its four quadrants within `max_radius_mm` holds some, so holes
//     wider than 2 × max_radius_mm, the background and the outside of an object's silhouette stay empty;
//   * the fit explains its data: residual RMS ≤ max_rms_mm after 3σ trimming, with ≥ 80 % of the points
//     kept, so windows across a depth edge, a crease or a rough surface are not filled.
// Filled pixels are flagged (PointCloud::filled), get confidence 0, spread NaN and pairs 0.
#pragma once

#include <opencv2/core.hpp>

#include "core/recon/point_cloud.h"

namespace mvhsi::recon {

struct HoleFillOptions {
  double max_radius_mm =
      4.0;  // a hole pixel needs matched pixels within this distance in every quadrant; 0 = off
  double max_rms_mm = 0.05;  // the local quadratic must fit the matched pixels around the hole this well
};

struct HoleFillStats {
  int candidates = 0;  // unmatched pixels inside the view
  int filled = 0;
  int radius_px = 0;  // max_radius_mm in pixels at the cloud's median depth
};

// Removes small islands of matched points (fewer than `max_area_px` pixels connected through neighbour
// depth steps ≤ max_step_mm): false matches in textureless regions come as such islands, while a real
// surface is one large connected region. Returns the number of points removed (pairs set to 0).
int removeSpeckles(PointCloud* cloud, int max_area_px, double max_step_mm);

// `rays`: CV_64FC2 normalised ray of every cloud pixel; `view_mask`: CV_8U, the view's valid pixels (holes
// are looked for only there); `focal_px`: the camera's focal length (converts max_radius_mm to pixels).
HoleFillStats fillHoles(PointCloud* cloud, const cv::Mat& rays, const cv::Mat& view_mask, double focal_px,
                        const HoleFillOptions& options);

}  // namespace mvhsi::recon
