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
//   * the fit explains its data: residual RMS (along its normal) ≤ max_rms_mm after 3σ trimming, with
//     ≥ 80 % of the points kept, so windows across a depth edge, a crease or a rough surface are not filled.
// Filled pixels are flagged (PointCloud::filled), get confidence 0, spread NaN and pairs 0.
#pragma once

#include <opencv2/core.hpp>

#include "core/recon/point_cloud.h"

namespace mvhsi::recon {

struct HoleFillOptions {
  double max_radius_mm =
      4.0;  // a hole pixel needs matched pixels within this distance in every quadrant; 0 = off
  double max_rms_mm = 0.05;  // the local quadratic must fit the matched pixels around the hole this well
  bool normal_rms = true;    // … measured along its normal (LocalSurface::rms_normal_mm), not in depth
};

struct HoleFillStats {
  int candidates = 0;  // unmatched pixels inside the view
  int filled = 0;
  int radius_px = 0;  // max_radius_mm in pixels at the cloud's median depth
};

// Removes small islands of matched points (less than `max_area_px` pixels' worth of surface, connected
// through neighbour depth steps ≤ max_step_mm): false matches in textureless regions come as such islands,
// while a real surface is one large connected region. With max_slope_deg > 0 an island's area is that of its
// surface: a pixel on a flank at θ to the line of sight counts 1/cos θ (θ up to max_slope_deg), so a strip of
// true matches on a steep flank, foreshortened in the image, is not taken for a speckle. Returns the number
// of points removed (pairs set to 0).
int removeSpeckles(PointCloud* cloud, int max_area_px, double max_step_mm, double max_slope_deg = 0);

// Removes the points (matched or filled) within radius_px of a depth jump of the cloud — neighbouring points
// more than max_step_px pixel footprints (z/f_px) apart in depth: a matching window there sees two surfaces,
// and where one of them has the stronger texture its match is that surface's depth (a silhouette over a
// textured background, the edge of a dressing); a strip of such matches stands off the surface, with filled
// points between. Returns the number removed.
int removeMatchesAtDepthJumps(PointCloud* cloud, int radius_px, double max_step_px, double focal_px);

// Removes the matched points that look like a silhouette: their own surface (the cloud's normal from its
// neighbours ±2 px) is inclined more than max_slope_deg to the line of sight and their matching window
// (radius_px around them) reaches past the end of the cloud's points on one side (fewer than a quarter of the
// points in one half of the window). A window over an occluding contour matches the contour, whose position
// differs from camera to camera, not the surface behind the pixel; the points there come out steep and wrong.
// Returns the number removed.
int removeMatchesAtSilhouettes(PointCloud* cloud, int radius_px, double max_slope_deg);

// `rays`: CV_64FC2 normalised ray of every cloud pixel; `view_mask`: CV_8U, the view's valid pixels (holes
// are looked for only there); `focal_px`: the camera's focal length (converts max_radius_mm to pixels).
HoleFillStats fillHoles(PointCloud* cloud, const cv::Mat& rays, const cv::Mat& view_mask, double focal_px,
                        const HoleFillOptions& options);

}  // namespace mvhsi::recon
