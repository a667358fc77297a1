// SPDX-License-Identifier: Apache-2.0
// The processing pipeline (`mvhsi fuse`, the daemon's default processing command): one capture directory →
// oximetry maps, the reconstructed surface, the CCD → centre-view registration and the surface carrying
// StO2, plus processed/results.json (core/capture/results.h) listing every file with its size and SHA-256.
// Without a rig calibration, or for a capture without a DSLR shot, only the oximetry part runs and the
// results say why (that is not an error).
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "core/calib/camera_model.h"
#include "core/io/ply.h"
#include "core/oximetry/oximetry.h"
#include "core/oximetry/tissue_map.h"
#include "core/registration/registration.h"
#include "core/spectral/reflectance.h"

namespace mvhsi::pipeline {

// Progress of a long job: stage, overall fraction 0–1 (non-decreasing), short message.
using ProgressFn = std::function<void(std::string_view stage, double progress, std::string_view message)>;

// What the 3-D reconstruction hands to fusion.
struct Surface {
  io::PlyData ply;                   // points or mesh in the centre camera frame, mm
  calib::CameraModel centre_camera;  // camera of `centre_view`
  cv::Mat centre_view;               // the DSLR centre-view image the surface was reconstructed from (BGR)
  std::optional<registration::Registration> ccd_to_centre;  // a transform stored in the rig file itself
  nlohmann::json report = nlohmann::json::object();         // the reconstruction's summary, for results.json
  std::vector<std::filesystem::path> files;                 // files it wrote (inside the output directory)
};

// Reconstructs a capture. `progress` fractions are 0–1 within the reconstruction.
using SurfaceProvider = std::function<StatusOr<Surface>(
    const std::filesystem::path& capture_dir, const std::filesystem::path& rig_path,
    const std::filesystem::path& out_dir, const ProgressFn& progress)>;

// Optional outputs (`mvhsi fuse --keep cloud,mesh,centre-sto2`). The fused surface (surface_oximetry.ply)
// carries the mesh's vertices, faces and per-vertex properties, reconstruction/{depth,confidence,spread}.tiff
// the dense cloud's data on the centre-view grid, and oximetry_sto2.tif with registration.json give StO2 in
// the centre view, so by default none of them is written again. When fusion does
// not run (no registration), the surface is written as reconstruction/mesh.ply (cloud.ply when it has no
// triangles) all the same, so a capture never loses its geometry.
struct KeepOutputs {
  bool cloud = false;        // reconstruction/cloud.ply: every valid centre-view point (~1 M points, 50 MB)
  bool mesh = false;         // reconstruction/mesh.ply beside the fused surface
  bool centre_sto2 = false;  // centre_sto2.tif: StO2 resampled into the DSLR centre view (float32, ~5 MB)
  // oximetry_residual.tif, reconstruction/confidence.tiff and spread.tiff (~5.7 MB): per-pixel diagnostics
  // of the fit and the matching; the fused surface carries residual, confidence and spread_mm per point.
  bool diagnostics = false;
};

// Parses "cloud,mesh,centre-sto2,diagnostics" (any subset and order, "" or "none" = none); InvalidArgument
// names an unknown item.
StatusOr<KeepOutputs> parseKeep(std::string_view list);

// The fused surface's vertex spacing in centre-view pixels (`mvhsi fuse --mesh-step`). On the demo rig a
// pixel is 0.052 mm on tissue at 169 mm, so 4 px is 0.21 mm: about the StO2 regularisation's sigma (0.2 mm)
// and under half the 11-px matching window (0.57 mm), so the vertices sample both the regularised map and the
// topography the matching resolves without aliasing. depth.tiff keeps the depth at every pixel.
inline constexpr int kSurfaceMeshStep = 4;

struct PipelineOptions {
  std::optional<std::filesystem::path> rig;  // rig calibration; none → oximetry only
  std::filesystem::path out_dir;             // empty → <capture>/processed
  oximetry::ModelOptions model;
  oximetry::BandSelection selection;
  spectral::ReflectanceOptions reflectance;
  bool diffusion_calibration = true;  // see oximetry::OximetryRequest
  bool conditioned_calibration = true;
  oximetry::RegularisationOptions regularisation;  // the shown map's kernel (pixel scale: registration)
  registration::RegistrationOptions registration;
  std::optional<std::filesystem::path> registration_file;  // reuse this transform instead of matching
  // Without registration_file: the rig's stored transform, i.e. its sidecar (registrationSidecar) when it
  // exists, else the one the surface provides from the rig file. A sidecar that cannot be read is skipped
  // with a warning naming it (the next source is used, finally SIFT matching); it never fails the
  // reconstruction.
  bool use_stored_registration = true;
  double registration_band_nm = 0.0;  // CCD image for matching: this band, or 0 = mean of all bands
  std::optional<std::filesystem::path> regions;  // polygons for region statistics (fusion::readRegions)
  KeepOutputs keep;  // also given to reconstructionProvider, which writes the reconstruction's files
};

struct PipelineResult {
  nlohmann::json results;                      // the content of results.json
  std::vector<std::filesystem::path> outputs;  // every file written, results.json last
  bool fused = false;                          // StO2 is on the surface
  std::vector<std::string> warnings;           // parts that were requested but could not be produced
};

// Errors (the capture cannot give oximetry: unreadable manifest, no white reference, bad bands; or the output
// directory cannot be written) are returned; a reconstruction or registration failure is not fatal: the
// oximetry (and reconstruction) results are kept and the failure is recorded in results.json and `warnings`.
// `clock` stamps results.json; `surface_provider` may be empty (then oximetry only, said so in the results).
StatusOr<PipelineResult> processCapture(const std::filesystem::path& capture_dir,
                                        const PipelineOptions& options,
                                        const SurfaceProvider& surface_provider, const ProgressFn& progress,
                                        const Clock& clock);

}  // namespace mvhsi::pipeline
