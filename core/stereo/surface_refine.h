// SPDX-License-Identifier: Apache-2.0
// Slanted-window refinement by surface-guided re-matching (docs/stereo.md, "Slanted surfaces"). A square,
// fronto-parallel window compares the right image unwarped, so on a sloped surface (disparity gradient
// ∂d/∂x, ∂d/∂y of a few tenths of a pixel per pixel) the two windows no longer see the same texture: the
// estimate is biased and, beyond ≈ 0.3–0.4 px/px, the match is lost. Here the first pass's disparities
// predict the surface — a local plane per point (first-order normalised convolution: weighted least squares
// of d = a + b·Δx + c·Δy with a Gaussian applicability, on a coarse grid, valid estimates only) — the right
// image is resampled along that prediction (R'(x, y) = R(x − p(x, y), y), Lanczos-4), and the same matcher is
// run again on (left, R') over a small residual range. Every window of the second pass therefore compares
// the left window with the right image resampled along the local plane (and curvature) of the surface: a
// slanted window at every pixel, with the box-sum matcher's speed. The residual d₂ gives the disparity
// d = d₂ + p(x − d₂, y). The second pass keeps the matcher's checks (score, cross-check on the warped pair,
// interior peak). Passes repeat on the merged map, each extending the matched surface by about the
// applicability radius into regions the previous pass lost.
#pragma once

#include <opencv2/core.hpp>

#include "core/base/status.h"
#include "core/stereo/stereo_matcher.h"

namespace mvhsi::stereo {

struct SurfaceRefineOptions {
  int passes = 3;             // warped re-matching passes (0 = off)
  int search_px = 8;          // residual disparities searched: [−search_px, search_px)
  int grid_step = 4;          // the surface prediction is fitted on a grid of this step (px), then bilinear
  double sigma_px = 12.0;     // Gaussian applicability of the local plane fit (px); reach ≈ 3σ beyond data
  double min_support = 0.03;  // Gaussian-weighted fraction of valid neighbours needed to predict
  // Minimal NCC of a warped pass's match (at least params.min_score): a window resampled along the right
  // surface explains the texture (NCC ≈ 0.9–1 on good texture); windows straddling a depth step, where the
  // smooth prediction blends two surfaces, stay around 0.4–0.6 and would otherwise be pulled onto the blend.
  double min_score = 0.7;
  // Where the current estimate and the warped pass are both valid, the one with the higher NCC is kept (the
  // window model that explains the texture better: slanted on slopes, fronto-parallel next to depth steps,
  // where the smooth prediction blends two surfaces). false: only fill invalid pixels.
  bool replace_by_score = true;
  // Where the prediction minifies the right image (a surface the right camera sees more frontally than the
  // left: > 1.25 right pixels per left pixel along the row), the warped image is low-passed to the left
  // pixel's footprint instead of point-sampled, so both windows see the texture at the same resolution.
  bool antialias = true;
};

struct SurfaceRefineStats {
  int passes = 0;
  int added = 0;     // pixels invalid before and matched by a warped pass
  int replaced = 0;  // valid pixels whose disparity a warped pass replaced (higher score)
};

// Predicted disparity of every pixel from the valid (finite) entries of `disparity` (CV_32F, NaN =
// invalid): the value at the pixel of the local weighted plane fit described above; NaN where the support is
// below min_support. Exposed for tests.
cv::Mat predictDisparitySurface(const cv::Mat& disparity, const SurfaceRefineOptions& options);

// warped(x, y) = right(x − pred(x, y), y) (CV_32F): cv::remap's Lanczos-4 (its weights, its 1/32-px steps)
// along the row only, since the warp moves pixels along rows, where remap would run its 8×8 kernel. NaN
// predictions and taps outside the row give 0 (remap's constant border). Exposed for tests.
void warpAlongRows(const cv::Mat& right, const cv::Mat& pred, cv::Mat* warped);

// Replaces the samples of `warped` (right resampled at x − pred(x), CV_32F) where the warp minifies the right
// image by more than 1.25 with a Gaussian-weighted average over the left pixel's footprint in `right`
// (variance (stretch² − 1)/12 px², the box the left pixel integrated beyond the right pixel's own). Exposed
// for tests.
void antialiasMinifiedWarp(const cv::Mat& right, const cv::Mat& pred, cv::Mat* warped);

// Refines `initial` (a match of left/right with `params` by `matcher`, or any disparity map on the left
// grid) by options.passes warped passes of `matcher`. left/right: as for StereoMatcher::match. Returns the
// merged map (disparity, valid, score: the score of the pass that produced each value).
StatusOr<DisparityMap> refineOnPredictedSurface(StereoMatcher& matcher, const cv::Mat& left,
                                                const cv::Mat& right, const MatchParams& params,
                                                const DisparityMap& initial,
                                                const SurfaceRefineOptions& options,
                                                SurfaceRefineStats* stats = nullptr);

}  // namespace mvhsi::stereo
