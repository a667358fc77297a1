// SPDX-License-Identifier: Apache-2.0
// The pipeline's SurfaceProvider backed by core/recon: reads the rig calibration, reconstructs the capture's
// DSLR shot, writes the reconstruction's own outputs (depth/confidence/spread TIFF, the cloud/mesh PLY that
// `keep` asks for, its results.json) into <out>/reconstruction/, and hands fusion the mesh (or the cloud when
// no triangles could be formed), the centre camera and the centre-view image. A rig file that also carries a
// 3×3 `ccd_to_centre_homography` supplies that CCD → centre-view transform. The rig's registration sidecar is
// not read here but by the pipeline's registration stage, so a corrupt one cannot fail the reconstruction.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/base/clock.h"
#include "core/pipeline/pipeline.h"
#include "core/recon/reconstructor.h"

namespace mvhsi::pipeline {

// A rig and its prepared reconstructor (ray and rectification tables, ~0.5 s to build for a 12 MP rig), kept
// by a long-lived process (`mvhsi fuse --serve`) from one capture to the next. It holds the last rig asked
// for, recognised by the rig file's content, so a re-calibrated rig is prepared again. One option set per
// cache; not thread-safe.
class ReconstructorCache {
 public:
  struct Entry {
    views::Rig rig;
    std::unique_ptr<recon::Reconstructor> reconstructor;  // null until prepared (prepare())
    Status prepare(const recon::ReconstructionOptions& options);
  };
  // The entry of `rig_path`: the one kept when the file is the one read last, else the rig read now (with no
  // reconstructor yet: the provider prepares it once the shot has been read and checked).
  StatusOr<Entry*> get(const std::filesystem::path& rig_path);

 private:
  std::string rig_text_;
  std::optional<Entry> entry_;
};

// `clock` (and `cache`, when given) must outlive the provider. `keep` chooses whether cloud.ply and mesh.ply
// are written (the depth, confidence and spread TIFFs and results.json always are); pass the pipeline's
// PipelineOptions::keep. Without a cache each call reads the rig and prepares its reconstructor.
SurfaceProvider reconstructionProvider(const recon::ReconstructionOptions& options, const Clock& clock,
                                       const KeepOutputs& keep = {}, ReconstructorCache* cache = nullptr);

// The registration a capture needs, measured on that capture: CCD reflectance (band `band_nm`, or the band
// mean when 0) onto the DSLR centre view cut with the rig's layout. For a textured target shot once per rig
// set-up; the result is what `mvhsi fuse --registration` (or the rig's sidecar, registrationSidecar) reuses.
StatusOr<registration::Registration> registerCapture(const std::filesystem::path& capture_dir,
                                                     const std::filesystem::path& rig_path,
                                                     const registration::RegistrationOptions& options,
                                                     double band_nm = 0.0);

// <rig dir>/<rig stem>.registration.json: the stored CCD → centre-view transform of a rig (the rig file
// itself is hashed, so the transform lives beside it). fuse uses it when no --registration is given.
std::filesystem::path registrationSidecar(const std::filesystem::path& rig_path);

}  // namespace mvhsi::pipeline
