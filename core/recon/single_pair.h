// SPDX-License-Identifier: Apache-2.0
// Which points resting on one pair's match alone the reconstruction keeps. A single pair has no second
// opinion: a match pixels off (a checker edge matched along itself, the wrong period of a repeating pattern,
// a window straddling a silhouette) looks as good as a right one, so a single-pair point is kept only where
// independent evidence confirms it (docs/reconstruction.md §3, "Single-pair points"):
//   1. near points on which two or more pairs agree, the smooth surface through those points (fitted over the
//      support radius) decides: a point within tolerance_px of its pair's disparity of it (plus the surface's
//      own depth step per pixel) is kept; one that is not is removed where the surface interpolates
//      (supporting points in every quadrant around it). The points it confirms join the surface and the
//      rule is applied again next to them (up to max_passes), so a region only one pair sees grows from
//      its multi-pair border along the surface;
//   2. elsewhere (towards a flank only one mirror camera sees well, or an edge) its own surface must explain
//      why the other pairs have no agreeing match: its camera sees it clearly best (the fusion's visibility
//      argument, evaluated with its own normal against every camera), its own surface covers its matching
//      window (at least a quarter of each half: a window reaching past a silhouette matches the silhouette,
//      not the surface), and its match is strong (NCC ≥ min_score).
// Points that fail are removed from the cloud (pairs 0), so hole filling may interpolate them from the
// confirmed surface around.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/recon/depth_fusion.h"
#include "core/recon/point_cloud.h"

namespace mvhsi::recon {

struct SinglePairOptions {
  bool enabled = true;
  // The multi-pair surface around a single-pair point: the points within this distance (at the cloud's
  // median depth) fitted by recon/local_surface.h, which must explain them to this RMS.
  double support_radius_mm = 2.0;
  double max_fit_rms_mm = 0.05;
  // Passes of rule 1, each reaching half the support radius beyond the points confirmed so far.
  int max_passes = 16;
  // How close to that surface a point must be, in pixels of its pair's disparity (plus the surface's depth
  // step per pixel): 2σ of the least precise match kept (max_disparity_sigma_px 0.25), since a single pair
  // has no second opinion to average with.
  double tolerance_px = 0.5;
  double min_score = 0.9;  // NCC a point decided by visibility needs
  // removeOffSurfaceMatches: how far (in disparity pixels, plus the surface's depth step per pixel) any
  // matched point may be from the smooth surface through the matched points around it; 0 = no check.
  double off_surface_tolerance_px = 0.5;
};

struct SinglePairStats {
  int candidates = 0;    // single-pair points of the fused cloud
  int by_surface = 0;    // decided by the surrounding multi-pair surface
  int kept_surface = 0;  // … and consistent with it
  int kept_visible = 0;  // decided by visibility, window and score, and kept
  int not_visible = 0;   // … removed: its camera does not see it clearly best
  int past_surface = 0;  // … removed: its own surface does not cover its window
  int weak = 0;          // … removed: NCC below min_score
  int removed = 0;
};

// `single_pair`: fuseDepths' map of the pair behind each single-pair point (k + 1); depth, score,
// mm_per_px_at_1mm: as for fuseDepths; `focal_px`: the centre camera's focal length; `window_px`: the
// matching window's side.
SinglePairStats confirmSinglePairPoints(PointCloud* cloud, const cv::Mat& single_pair,
                                        const std::vector<cv::Mat>& depth, const std::vector<cv::Mat>& score,
                                        const std::vector<double>& mm_per_px_at_1mm, const cv::Mat& rays,
                                        const FusionOptions& fusion, double focal_px, int window_px,
                                        const SinglePairOptions& options);

// Every matched point, fused or single-pair, must lie on the smooth surface through the matched points
// around it (the quadratic of local_surface.h over the support radius, robustly trimmed, RMS ≤
// max_fit_rms_mm) within off_surface_tolerance_px of the pairs' disparity pixel plus the surface's depth step
// per pixel, where that surface interpolates (matched points in every quadrant around it). Two pairs can
// agree on a wrong depth (a window on an edge seen at a slant, within the fusion's slope-widened tolerance);
// their point then stands off the surface its neighbours define. Returns the number of points removed.
int removeOffSurfaceMatches(PointCloud* cloud, const std::vector<double>& mm_per_px_at_1mm,
                            const FusionOptions& fusion, double focal_px, const SinglePairOptions& options);

}  // namespace mvhsi::recon
