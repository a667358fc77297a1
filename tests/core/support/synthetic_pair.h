// SPDX-License-Identifier: Apache-2.0
// Rectified stereo pairs with known dense disparity, for tests and bench/stereo (no real data set with
// ground truth ships with Debian). A scene is a set of textured surfaces described by their disparity in
// left-image coordinates; the right image is rendered by solving x − d(x, y) = x_r for every surface and
// keeping the nearest (largest disparity), so occlusions and foreshortening come out of the geometry.
// Textures are band-limited noise (a DFT with a 1/f amplitude spectrum cut at max_frequency), sampled off
// the grid with a 16-tap Lanczos kernel whose error for that band is ~1e-3 of the texture contrast, then a
// sensor adds shot + read noise and quantises.
#pragma once

#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::stereo {

struct SyntheticSurface {
  // Disparity in px at left-image position (x, y); |∂d/∂x| must stay < 1 (no self-occlusion).
  std::function<double(double x, double y)> disparity;
  // Where the surface exists, in left-image coordinates; empty = everywhere.
  std::function<bool(double x, double y)> covers;
  double contrast = 1.0;          // texture std as a fraction of SyntheticSensor::texture_std (0 = flat)
  double stripe_period_px = 0.0;  // > 0: vertical sinusoidal stripes of this period instead of noise
  std::uint64_t texture_seed = 1;
};

struct SyntheticSensor {
  cv::Size size{320, 240};
  int depth = CV_8U;            // CV_8U, CV_16U or CV_32F
  double texture_mean = 128.0;  // grey levels of the output
  double texture_std = 30.0;
  double max_frequency = 0.30;         // cycles/px, band limit of the texture (Nyquist is 0.5)
  double read_noise = 0.5;             // grey levels rms, both images
  double electrons_per_level = 150.0;  // shot noise: variance = value / this (0 = none)
  double right_gain = 1.0;             // right = gain·value + offset before noise (photometric change)
  double right_offset = 0.0;
  std::uint64_t noise_seed = 7;
};

struct SyntheticPair {
  cv::Mat left, right;  // sensor depth
  cv::Mat disparity;    // CV_32F true disparity of the visible surface on the left grid
  cv::Mat occluded;     // CV_8U 255 where the left pixel is hidden in (or outside) the right image
};

// InvalidArgument for an empty scene, a bad size/depth or a surface without a disparity function.
StatusOr<SyntheticPair> renderSyntheticPair(const std::vector<SyntheticSurface>& surfaces,
                                            const SyntheticSensor& sensor);

// Ready-made scenes (disparities in px; size from the sensor).
// d = d0 + gx·x + gy·y over the whole frame.
std::vector<SyntheticSurface> planeScene(double d0, double gx, double gy, std::uint64_t seed = 1);
// d = d0 + amplitude·sin(2πx/period)·cos(2πy/period): a smooth curved surface.
std::vector<SyntheticSurface> sinusoidScene(double d0, double amplitude, double period_px,
                                            std::uint64_t seed = 1);
// Background plane at d_back with a fronto-parallel rectangle at d_front > d_back in front of it; the band
// of width d_front − d_back left of the rectangle is occluded in the right image.
std::vector<SyntheticSurface> stepScene(double d_back, double d_front, cv::Rect2d front,
                                        std::uint64_t seed = 1);

}  // namespace mvhsi::stereo
