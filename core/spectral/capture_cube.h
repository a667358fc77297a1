// SPDX-License-Identifier: Apache-2.0
// Reads the spectral part of a capture directory (docs/capture-format.md, schema mvhsi.capture/1): the band
// frames listed in manifest.json plus their white and dark references, as cubes ready for computeReflectance.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/capture/types.h"
#include "core/spectral/cube.h"
#include "core/spectral/reflectance.h"

namespace mvhsi::spectral {

struct CaptureSpectral {
  std::filesystem::path dir;
  std::string capture_id;
  capture::CaptureKind kind = capture::CaptureKind::Subject;
  capture::SpectralMode mode = capture::SpectralMode::Lctf;
  capture::CaptureState state = capture::CaptureState::Complete;
  SpectralCube sample;  // counts, bands in manifest index order (empty: reference capture)
  std::optional<SpectralCube> white, dark;  // present when every band lists one
  std::optional<std::filesystem::path>
      dslr_file;  // absolute path of the DSLR still, when the capture has one
  std::vector<std::string> notes;

  // White/dark as CalibrationFrames; FailedPrecondition naming the capture when it has no white reference.
  StatusOr<CalibrationFrames> calibrationFrames() const;
};

struct CaptureReadOptions {
  bool require_complete = true;   // FailedPrecondition unless manifest state is "complete"
  bool verify_checksums = false;  // DataLoss when a listed file's SHA-256 differs from the manifest
};

// NotFound when the directory or manifest is missing; InvalidArgument naming the manifest field for schema
// errors; NotFound naming the file for a missing band/reference frame; InvalidArgument when the capture has
// no spectral bands (e.g. a DSLR-only capture).
StatusOr<CaptureSpectral> readCaptureSpectral(const std::filesystem::path& capture_dir,
                                              const CaptureReadOptions& options = {});

}  // namespace mvhsi::spectral
