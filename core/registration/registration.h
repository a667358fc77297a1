// SPDX-License-Identifier: Apache-2.0
// Co-registration of the hyperspectral CCD image onto the DSLR centre view (paper §2.3): SIFT features on
// both, Lowe's ratio test, a RANSAC fit of a homography, affine or similarity transform, then the inlier
// residual. The transform maps CCD pixel coordinates to centre-view pixel coordinates ((0,0) = centre of the
// top-left pixel on both). A transform can also come from a file (a previous registration or the rig
// calibration).
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

#include "core/base/status.h"

namespace mvhsi::registration {

enum class TransformModel { Homography, Affine, Similarity };
std::string_view modelName(TransformModel model);  // "homography" | "affine" | "similarity"
StatusOr<TransformModel> parseModel(std::string_view name);

struct RegistrationOptions {
  TransformModel model = TransformModel::Homography;
  double ratio = 0.75;               // Lowe ratio test: best/second-best descriptor distance
  double ransac_threshold_px = 3.0;  // inlier distance in the fixed image
  // Below this many RANSAC inliers the registration fails. The paper needs ≥ 3 matches to solve an affine;
  // 3–4 points fit any transform exactly and say nothing about its error, so the default asks for enough to
  // measure a residual.
  int min_inliers = 12;
  double max_rms_px = 2.0;  // inlier RMS above this fails (wrong match, or the model does not fit the scene)
  int max_features = 0;     // SIFT features per image (0 = all)
  // SIFT runs on each image resampled by this factor (area average); keypoints are given back in the image's
  // own pixels. OpenCV's SIFT first doubles its input, so at 0.5 its first octave has the image's own
  // resolution: a quarter of the pixels, a quarter to a third of the features. 0 = automatic
  // (featureScaleFor). Else in (0, 1].
  double feature_scale = 0.0;
  // Tissue texture is faint and the two cameras see it with different spectral weights and tone curves: both
  // images are locally contrast-equalised (CLAHE, this clip limit; 0 = off) and SIFT keeps weaker extrema
  // than its default 0.04.
  double clahe_clip = 3.0;
  double sift_contrast_threshold = 0.01;
};

struct Registration {
  cv::Matx33d moving_to_fixed = cv::Matx33d::eye();  // homogeneous: fixed ≃ H · (x_moving, y_moving, 1)
  TransformModel model = TransformModel::Homography;
  std::string source;  // "sift" or the file it was loaded from
  int keypoints_moving = 0, keypoints_fixed = 0;
  int matches = 0;  // after the ratio test
  int inliers = 0;
  double rms_px = 0.0, median_px = 0.0, max_px = 0.0;  // inlier reprojection error in the fixed image
  cv::Size moving_size, fixed_size;

  cv::Point2d apply(const cv::Point2d& moving) const;
};

// 8-bit grey for feature detection: colour → luminance, then a 0.5–99.5 percentile stretch (so 12-bit CCD
// counts, reflectance floats and 8-bit DSLR images look alike), then CLAHE when clahe_clip > 0. Non-finite
// values → 0.
cv::Mat toGray8(const cv::Mat& image, double clahe_clip = 0.0);

// The factor SIFT resamples an image of `size` by: options.feature_scale, or when that is 0, 0.5 for images
// of ≥ 1 Mpx and 1 below. At the rig's full size (1.4 and 2.0 Mpx) 0.5 makes SIFT and matching 4× cheaper
// for +0.05 px on the median error against the simulator's truth (< 0.1 CCD pixel, 1/30 of the StO2 map's
// smoothing); on a half-resolution rig the doubled octave holds most of the few matches (docs/oximetry.md
// §6).
double featureScaleFor(cv::Size size, const RegistrationOptions& options);

// Registers `moving` (the CCD band or band mean: any depth, 1 channel) onto `fixed` (the DSLR centre view:
// grey or BGR). FailedPrecondition with the counts found when features, matches or inliers are too few, or
// when the inlier RMS exceeds max_rms_px; InvalidArgument for empty images.
StatusOr<Registration> registerImages(const cv::Mat& moving, const cv::Mat& fixed,
                                      const RegistrationOptions& options = {});

// JSON file {"schema":"mvhsi.registration/1", "moving_to_fixed":[[...],[...],[...]], "model", "inliers",
// "rms_px", ...}, written atomically.
Status saveRegistration(const std::filesystem::path& path, const Registration& registration);
// Reads such a JSON file, or an OpenCV YAML/XML file (e.g. the rig calibration) holding a 3×3 matrix under
// `ccd_to_centre_homography`. NotFound / InvalidArgument naming the file and key.
StatusOr<Registration> loadRegistration(const std::filesystem::path& path);

// Warps a CCD-grid map (CV_32F or CV_8U) into the fixed grid of `fixed_size`. Float maps are bilinear with
// NaN outside the CCD image and next to NaN pixels; 8-bit maps (quality flags) are nearest-neighbour with
// `outside_value` outside.
cv::Mat warpToFixed(const cv::Mat& moving_map, const Registration& registration, cv::Size fixed_size,
                    uint8_t outside_value = 0);

}  // namespace mvhsi::registration
