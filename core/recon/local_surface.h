// SPDX-License-Identifier: Apache-2.0
// A smooth surface fitted to a window of an organised cloud: inverse depth as a quadratic in the pixel
// coordinates (exact for a plane; within 1e-3 mm for a Ø 58 mm cylinder over a 6 mm window), least squares
// over the window's selected points, trimmed twice at 3 robust σ. Hole filling interpolates with it, and the
// single-pair evidence rule compares a single pair's depth with the multi-pair surface around it.
#pragma once

#include <opencv2/core.hpp>
#include <optional>

#include "core/recon/point_cloud.h"

namespace mvhsi::recon {

// A fit samples its window with a stride of ⌊side / kFitSampleSide⌋ (at least 1): 56 to 111 samples a side,
// enough for a smooth surface's six coefficients and the trimming, and a bound on the cost as windows grow.
inline constexpr int kFitSampleSide = 56;

struct LocalSurface {
  cv::Vec6d a;  // 1/z ≈ a0 + a1 x + a2 y + a3 x² + a4 xy + a5 y², x = (u − uc)/scale, …
  double uc = 0, vc = 0, scale = 1;  // pixel coordinates of the fit's centre and its length unit
  int samples = 0, kept = 0;         // points fitted, and kept by the trimming
  double rms_mm = 0;                 // depth residual RMS of the kept points
  // The same residuals' component along the fitted surface's normal (their distance to it): on a flank at θ
  // to the line of sight a point a little off along the surface is cos θ less off it than its depth says.
  // Converted down to 80° at most (the silhouette band keeps the depth residual's 1/cos 80°).
  double rms_normal_mm = 0;
  double z_min = 0, z_max = 0;  // depth range of the points
  // The points' extent across their narrowest direction (px, √ of the smaller eigenvalue of their positions'
  // covariance): a strip of points determines the surface along itself only.
  double narrow_extent_px = 0;
  // Depth at cloud pixel (u, v); NaN where the quadratic's inverse depth is not positive.
  double depthAt(double u, double v) const;
};

// Fits the points of `cloud` where `select` (CV_8U on the cloud's grid) is set, inside `tile` grown by
// `radius` pixels on every side and clipped to the grid, sampled with the stride ⌊side / sample_side⌋ (at
// least 1); `focal_px` (the camera's focal length) converts depth residuals to normal distances
// (rms_normal_mm = rms_mm with 0). nullopt with fewer than 30 points or a singular fit.
std::optional<LocalSurface> fitLocalSurface(const PointCloud& cloud, const cv::Mat& select,
                                            const cv::Rect& tile, int radius, double focal_px,
                                            int sample_side = kFitSampleSide);

}  // namespace mvhsi::recon
