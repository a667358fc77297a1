// SPDX-License-Identifier: Apache-2.0
// `mvhsi reconstruct CAPTURE_DIR --rig rig.yml --out OUT`: reads a capture directory (docs/capture-format.md:
// manifest.json, dslr/multiview.tiff), reconstructs it, and writes into OUT
//   depth.tiff            float32 depth z (mm) on the centre-view grid, NaN where unknown
//   confidence.tiff       float32 0..1;  spread.tiff  float32 mm (spread of the fused pairs); both only with
//                         CaptureOutputOptions::write_diagnostics (the PLYs carry them per point)
//   surface_quality.tiff  uint8: how each point was obtained (recon::SurfaceQuality)
//   cloud.ply             the organised cloud's valid points: colour, normals, confidence, spread_mm, pairs,
//                         filled, surface_quality, u_px, v_px
//   mesh.ply              triangle mesh with the same per-vertex properties
//   results.json          schema mvhsi.reconstruction/1: capture and rig identities, per-pair statistics,
//                         matched / filled shares, timings, and every file written with its SHA-256
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/base/clock.h"
#include "core/base/status.h"
#include "core/io/ply.h"
#include "core/recon/reconstructor.h"
#include "core/views/rig.h"

namespace mvhsi::recon {

struct CaptureOutputOptions {
  io::PlyFormat ply_format = io::PlyFormat::kBinaryLittleEndian;
  bool write_cloud = true;
  bool write_mesh = true;
  bool write_obj = false;
  bool write_diagnostics = true;  // confidence.tiff and spread.tiff
};

// What reconstructCapture read from the capture directory.
struct CaptureInput {
  std::string capture_id;
  std::string rig_calibration_id;  // the calibration the capture was taken with (may be empty)
  cv::Mat image;                   // the DSLR multiview still
  std::filesystem::path image_path;
};

// NotFound for a missing directory, manifest or image (naming it); FailedPrecondition for a capture that is
// not complete; DataLoss for an unreadable image; InvalidArgument for a malformed manifest.
StatusOr<CaptureInput> readCapture(const std::filesystem::path& capture_dir);

// Reconstructs and writes the outputs; returns the results JSON (also written as OUT/results.json).
StatusOr<nlohmann::json> reconstructCapture(const std::filesystem::path& capture_dir, const views::Rig& rig,
                                            const ReconstructionOptions& options,
                                            const std::filesystem::path& out_dir, const Clock& clock,
                                            const CaptureOutputOptions& output = {});

// Writes a finished reconstruction (used by reconstructCapture and by tools that reconstruct images
// directly); returns the results JSON.
StatusOr<nlohmann::json> writeReconstruction(const Reconstruction& r, const views::Rig& rig,
                                             const ReconstructionOptions& options,
                                             const std::filesystem::path& out_dir, const Clock& clock,
                                             const CaptureOutputOptions& output, nlohmann::json provenance);

}  // namespace mvhsi::recon
