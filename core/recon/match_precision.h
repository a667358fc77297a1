// SPDX-License-Identifier: Apache-2.0
// How precisely a window match of a rectified pair locates its disparity, from the window's own content: the
// Cramér–Rao bound of a shift along the epipolar line estimated from N pixels with independent noise σ_n in
// both images, σ_d² = 2σ_n² / Σ g_x², with g_x the left image's gradient along the epipolar line (its noise
// share N·σ_n²/2 removed). The noise comes from the match itself: for windows that see the same texture,
// NCC = σ_s²/(σ_s² + σ_n²), so σ_n² = var(window)·(1 − NCC) — what the two windows do not share, sensor noise
// and what the window model misses. A window whose texture runs along the epipolar line (an edge of a printed
// square parallel to it: the aperture problem) or that holds little more than noise has no gradient across
// the line to locate the match with: its σ_d is large, and its match — however high its NCC — can be pixels
// off; the reconstruction does not use such matches (docs/reconstruction.md §3).
#pragma once

#include <opencv2/core.hpp>

#include "core/stereo/stereo_matcher.h"

namespace mvhsi::recon {

// σ_d (px, CV_32F on the left grid) of every match of `dm` (NaN where there is none, +∞ where the window has
// no gradient across the epipolar line beyond its noise). `left`: the rectified left image the matches were
// made on; `window`: the matching window's side. Matches without a finite score (matchers that give none) get
// NaN.
cv::Mat disparitySigma(const cv::Mat& left, const stereo::DisparityMap& dm, int window);

// The bias (px, CV_32F, NaN where no match) of a window match whose texture lies off the window's centre on a
// surface whose disparity changes across the window: the match locates the disparity where the window's
// gradient energy along the epipolar line is (its centroid δ, px from the centre), so the centre pixel gets
// the disparity of a point δ away, off by ∇d·δ (∇d from the disparity map's own neighbours ±2 px). A pixel
// beside a printed edge on a slanted board, with no texture of its own, is the typical case: its window
// matches the edge. Counted only for a lone feature (|δ| ≥ a fifth of the window; 0 below).
cv::Mat disparityOffsetBias(const cv::Mat& left, const stereo::DisparityMap& dm, int window);

}  // namespace mvhsi::recon
