// SPDX-License-Identifier: Apache-2.0
// The stages of processCapture (pipeline.cpp), in the order they run, and the state they hand on. Internal
// to core/pipeline.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/capture/results.h"
#include "core/fusion/fusion.h"
#include "core/oximetry/oximetry_run.h"
#include "core/pipeline/pipeline.h"

namespace mvhsi::pipeline {

// Overall progress fractions at which each stage starts.
inline constexpr double kOximetryStart = 0.02, kReconStart = 0.25, kRegistrationStart = 0.80,
                        kFusionStart = 0.88, kWriteStart = 0.95;

// One processCapture call: its inputs and what the stages have produced so far.
struct Run {
  std::filesystem::path capture_dir, out_dir;
  const PipelineOptions& options;
  ProgressFn progress;
  capture::Results results{};
  std::vector<std::filesystem::path> files{};   // written so far, listed in results.json at the end
  std::optional<std::filesystem::path> dslr{};  // the DSLR still, when the capture has one on disk
  std::string skip{};                           // why the next part does not run ("" = it does)
  oximetry::OximetryRun oximetry{};
  std::optional<Surface> surface{};
  std::optional<registration::Registration> registration{};
  std::optional<fusion::PointOximetry> values{};  // StO2 at the surface's points
  std::vector<cv::Point2f> centre_px{};           // where those points are in the centre view
  bool fused = false;
};

// Reflectance and StO2 maps: the part every capture must give (its errors are the pipeline's).
Status runOximetry(Run& run);
// The surface, when a rig, a DSLR shot and a provider are there; a failure is a warning.
void reconstructSurface(Run& run, const SurfaceProvider& provider);
// CCD → centre view from the given file, the rig's sidecar, the rig file, or SIFT on this capture.
Status registerCcd(Run& run);
// The tissue mask's smoothing at the pixel scale the registration gives (nominal without one), and every
// oximetry file (writeOximetryOutputs).
Status writeOximetryMaps(Run& run);
// StO2 sampled at the surface's points: the fused PLYs, the centre-view map and overlay.
Status fuseOntoSurface(Run& run);
// Statistics in the regions of options.regions; problems are warnings.
void regionStatistics(Run& run);

}  // namespace mvhsi::pipeline
