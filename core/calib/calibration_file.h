// SPDX-License-Identifier: Apache-2.0
// Calibration files: OpenCV FileStorage YAML that any OpenCV program can read (camera_matrix,
// distortion_coefficients, image_width, image_height as in OpenCV's samples), plus
//   schema: "mvhsi.calibration/1", kind, id (unique: "cal-YYYYMMDDTHHMMSSZ-xxxxxx"), created_at, software,
//   and as the last line content_sha256: SHA-256 of every byte before that line.
// Captures and results reference a calibration by {id, content_sha256}; reading verifies the hash, so a
// truncated or edited file is refused (DataLoss) instead of silently giving a different geometry.
// Also writes ROS camera_info YAML (camera_calibration_parsers format, plumb_bob model).
#pragma once

#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <string>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "core/calib/camera_model.h"
#include "core/calib/mono_calibration.h"

namespace mvhsi::calib {

inline constexpr const char* kCalibrationSchema = "mvhsi.calibration/1";

struct CalibrationIdentity {
  std::string id;              // unique per calibration run
  std::string content_sha256;  // filled in when written / verified when read
  std::string created_at;      // ISO 8601 UTC
  std::string software;        // "mvhsi 0.1.0 (git)"
  std::string kind;            // "camera", "stereo_pair", "rig"
  bool verified = false;       // read back with a matching hash (false for foreign OpenCV files)
};

// A fresh identity: id from the wall time and 24 random bits, created_at, software version.
CalibrationIdentity newCalibrationIdentity(const Clock& clock, std::string kind);
std::string isoUtc(Clock::WallTime t);

// Writes a calibration file: header fields from `identity`, then whatever `body` writes, then the hash line.
// Returns the content hash (also stored in identity->content_sha256).
Status writeCalibrationFile(const std::filesystem::path& path, CalibrationIdentity* identity,
                            const std::function<void(cv::FileStorage&)>& body);

// Opens a calibration file for reading: verifies the hash (DataLoss if it does not match), checks that
// `kind` matches when the file has one (InvalidArgument otherwise) and hands the parsed storage to `body`.
// Files without an mvhsi header (e.g. OpenCV's own calibration output) are accepted with verified = false
// when `allow_foreign` is set.
StatusOr<CalibrationIdentity> readCalibrationFile(
    const std::filesystem::path& path, std::string_view kind, bool allow_foreign,
    const std::function<Status(const cv::FileNode& root)>& body);

// Camera (mono) calibration file.
struct CameraCalibrationFile {
  CalibrationIdentity identity;
  CameraModel camera;
  double rms_px = 0;
  std::vector<CornerSet> corner_sets;  // the used views' corners, when the file has them (mvhsi files do)
};
Status writeCameraCalibration(const std::filesystem::path& path, const MonoCalibration& calibration,
                              CalibrationIdentity* identity);
StatusOr<CameraCalibrationFile> readCameraCalibration(const std::filesystem::path& path);

// Reads the matrix at `node` (OpenCV's `!!opencv-matrix`; absent: an empty matrix). InvalidArgument naming
// `what` when its rows × cols exceed its data: OpenCV allocates rows × cols before it compares them with the
// data, so a corrupt size in a small file became a multi-GiB allocation (found by fuzzing,
// tests/fuzz/corpus/calibration/regress-*). Call inside readCalibrationFile's body (OpenCV may throw).
Status readMatrix(const cv::FileNode& node, std::string_view what, cv::Mat* out);

// The largest image side a calibration file may give (the DSLR's 4288 px with room for larger sensors).
inline constexpr int kMaxCalibrationImageSide = 16384;

// Reads a camera model stored under `node` (camera_matrix, distortion_coefficients, image_width/height).
StatusOr<CameraModel> readCameraModel(const cv::FileNode& node, std::string_view where);
void writeCameraModel(cv::FileStorage& fs, const CameraModel& camera);

// ROS camera_info YAML for one (sub)camera: R = rectification, P = 3×4 projection (as ROS defines them).
Status writeRosCameraInfo(const std::filesystem::path& path, std::string_view camera_name,
                          const CameraModel& camera, const cv::Matx33d& R = cv::Matx33d::eye(),
                          const cv::Matx34d* P = nullptr);

}  // namespace mvhsi::calib
