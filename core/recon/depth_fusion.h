// SPDX-License-Identifier: Apache-2.0
// Fusion of the (up to four) real–virtual pairs' depths on the centre view's grid into one organised cloud:
// per pixel, the pairs that agree with the median within their own tolerance are averaged with
// inverse-variance weights; where several pairs give depths and none agree, the one whose camera sees its own
// surface clearly best is kept (visibility arbitration).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "core/recon/point_cloud.h"

namespace mvhsi::recon {

// How fuseDepths decides which pairs' depths to trust at a pixel.
struct FusionOptions {
  // A pair's depth is an outlier when it differs from the per-pixel median by more than this many pixels of
  // its own disparity (z²/(f·B) mm per pixel) ...
  double tolerance_px = 1.0;
  // ... plus, with slope_tolerance, the depth step between neighbouring pixels of its own surface (at most
  // max_slope_factor times the disparity pixel): on a flank seen at a steep angle a match a pixel off along
  // the surface is off by that step, which no fixed tolerance covers.
  bool slope_tolerance = true;
  double max_slope_factor = 3.0;
  int min_pairs = 1;  // fewer agreeing pairs → no point (2 = reject pixels seen by one pair)
  // Visibility arbitration where several pairs give depths and no two agree: the estimate whose own local
  // surface faces its camera best (cosine of the incidence ≥ min_visibility_cos and by visibility_margin
  // better than any other's) is kept as a single-pair point. camera_centres: each pair's (virtual) camera
  // centre in the centre camera's frame (mm), which the Reconstructor takes from the rig; empty, or
  // visibility_margin 0, turns it off.
  std::vector<cv::Vec3d> camera_centres;
  double min_visibility_cos = 0.3;
  double visibility_margin = 0.15;
};

// Fuses per-pair depths on the centre grid into `cloud` (xyz, confidence, spread_mm, pairs). depth[k],
// score[k]: CV_32F, NaN where pair k has no depth; mm_per_px_at_1mm[k] = 1/(f·B) of pair k, so z²·that is the
// depth step of one pixel of disparity; rays: CV_64FC2 normalised ray per pixel. Per pixel: the median of the
// available depths; pairs within their tolerance (FusionOptions) of it are inliers (with two pairs: they must
// agree with each other); fewer than two inliers among several pairs → the visibility arbitration or no
// point; the inliers are averaged with inverse-variance weights (variance ∝ tolerance²).
// `used[k]`/`offered[k]` count pair k's inlier and available pixels; `single_pair` (CV_8U) is set to k + 1
// where the point rests on pair k alone, 0 elsewhere.
void fuseDepths(const std::vector<cv::Mat>& depth, const std::vector<cv::Mat>& score,
                const std::vector<double>& mm_per_px_at_1mm, const cv::Mat& rays,
                const FusionOptions& options, PointCloud* cloud, std::vector<int>* used = nullptr,
                std::vector<int>* offered = nullptr, cv::Mat* single_pair = nullptr);

// A pair's depth tolerance at (u, v) (mm): one pixel of its disparity, z²/(f·B), plus with slope_tolerance
// its own depth step between neighbouring pixels (at most max_slope_factor disparity pixels).
double pairToleranceMm(const cv::Mat& depth, double mm_per_px_at_1mm, int u, int v, const FusionOptions& o);

// The unit normal of a pair's own surface at (u, v), facing the centre camera, from its neighbours `step`
// pixels away; false where one is missing.
bool pairSurfaceNormal(const cv::Mat& depth, const cv::Mat& rays, int u, int v, int step, cv::Vec3d* normal);

}  // namespace mvhsi::recon
