// SPDX-License-Identifier: Apache-2.0
// The multiview DSLR shot through the mirror tube, with per-pixel ground truth.
//
// Pipeline: (1) per pixel, the centre ray (exact inverse distortion) through the tube to the scene;
// checkerboards are box-filtered over the pixel footprint analytically (exact area coverage of the
// squares), pixels on object/view boundaries are supersampled 4×4; (2) ring-light irradiance, exact at
// nodes every 8 px and interpolated where the surface is continuous (exact elsewhere); (3) depth-dependent
// thin-lens defocus + diffraction + lens blur; (4) vignetting, exposure, shot/read noise, 12-bit raw,
// optional Bayer mosaic/demosaic, sRGB 8-bit or linear 16-bit output. Deterministic for a seed.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

#include "core/base/status.h"
#include "sim/rig.h"
#include "sim/scene.h"
#include "sim/shading.h"

namespace mvhsi::sim {

struct DslrShotOptions {
  double shutter_s = 0.1;   // paper: 0.05–0.5 s
  double aperture_f = 8.0;  // f-number (exposure and defocus)
  int iso = 200;
  bool sixteen_bit = false;  // false: 8-bit sRGB (JPEG-like); true: linear 16-bit (raw DN · 65535/4095)
  bool truth = true;         // fill the ground-truth maps
  bool keep_radiance = false;
  uint64_t seed = 1;
  double time_s = 0.0;  // scene time (time-varying tissue)
  cv::Size size;        // empty: the camera's size; otherwise the intrinsics are scaled
};

struct DslrShot {
  cv::Mat image;  // CV_8UC3 or CV_16UC3, B,G,R
  int bit_depth = 8;
  cv::Mat raw;  // CV_16UC1 RGGB mosaic (12-bit DN) when dslr.bayer is on
  // Ground truth at each pixel's centre ray (empty when options.truth is false):
  cv::Mat view_id;     // CV_8UC1: view id (sim/mirror_tube.h), 255 = none
  cv::Mat object_id;   // CV_8UC1: scene object index + 1, 0 = none
  cv::Mat point;       // CV_32FC3: hit point (x, y, z) in the real camera frame, mm; NaN = none
  cv::Mat normal;      // CV_32FC3: unit surface normal (facing the camera path), NaN = none
  cv::Mat sto2;        // CV_32FC1: tissue StO2 (0..1), NaN elsewhere
  cv::Mat radiance;    // CV_32FC3 linear relative radiance before the sensor (keep_radiance)
  CameraModel camera;  // the (possibly scaled) camera used
};

// Renders shots one after another and keeps its working buffers (radiance and blur maps, ~200 MB at
// 12 MP) between them: on the VMs the project runs on, first-touching fresh pages costs ~15 % of a render
// (kernel page-fault path plus the stalled first stores), so series of shots (calibration sets, the
// simulated camera) should hold one renderer. Not thread-safe: one renderer per thread that renders.
class DslrRenderer {
 public:
  StatusOr<DslrShot> render(const Rig& rig, const Scene& scene, const DslrShotOptions& options);

 private:
  // The last shot's image, reused when its caller has let go of it (see outputImage).
  cv::Mat& outputImage(int rows, int cols, int type);
  cv::Mat radiance_, sigma_, output_;
  SkinTextureCache skin_textures_;  // the scattering-blurred skin textures, kept across shots
};

// One shot with fresh buffers (a DslrRenderer used once).
StatusOr<DslrShot> renderDslr(const Rig& rig, const Scene& scene, const DslrShotOptions& options);

// Scales intrinsics to another image size (pixel-centre convention: (c + 0.5)·s − 0.5).
CameraModel scaledCamera(const CameraModel& camera, cv::Size size);

}  // namespace mvhsi::sim
