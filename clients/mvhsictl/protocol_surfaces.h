// SPDX-License-Identifier: Apache-2.0
// The 3-D part of a run's report: which captures have a reconstructed surface, which ones the snapshots
// show, the per-vertex kinetics over all of them (core/oximetry/vertex_kinetics.h) and the snapshots
// (core/oximetry/surface_snapshot.h). Pure: the surfaces come in already downloaded.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/io/ply.h"
#include "core/oximetry/kinetics.h"

namespace mvhsi::ctl {

// A capture of the run whose event_update has a `surface`.
struct SurfaceCapture {
  std::string capture_id;
  double t_s = 0;                         // protocol time, at the middle of its sweep (as the StO2 series)
  std::optional<double> tissue_sto2_pct;  // its tissue ROI's mean (else the valid pixels')
};

// A snapshot: its file, its caption's name and the capture it shows.
struct Snapshot {
  std::string file, title;
  SurfaceCapture capture;
};

struct SurfacePlan {
  std::vector<SurfaceCapture> captures;  // in time order
  // Baseline (the last capture before the occlusion), end of occlusion (the last during it) and peak
  // hyperaemia (the reperfusion capture of the highest tissue StO2), those the run has.
  std::vector<Snapshot> snapshots;
};

SurfacePlan surfacePlan(const std::vector<SurfaceCapture>& captures,
                        const std::optional<oximetry::OcclusionPhases>& phases);

// One capture's processed/surface_oximetry.ply reduced to what the report needs.
struct CaptureSurface {
  std::vector<uint32_t> keys;  // oximetry::vertexKey(u_px, v_px)
  std::vector<float> sto2;     // fraction; NaN: no value
  // The mesh, kept only for the captures a snapshot shows (a run holds tens of surfaces).
  std::vector<cv::Vec3f> vertices_mm;
  std::vector<cv::Vec3i> faces;
};
using SurfaceMap = std::map<std::string, CaptureSurface>;

// InvalidArgument when the PLY lacks u_px, v_px or sto2 (not a fused surface of this project).
StatusOr<CaptureSurface> captureSurface(io::PlyData ply, bool keep_mesh);

// What the report adds for the 3-D part: kinetics.json's `vertices` (null without surfaces), the HTML
// section, the snapshot PNGs and vertex_kinetics.ply.
struct SurfaceReport {
  nlohmann::json vertices;
  std::string html;
  std::vector<std::pair<std::string, std::string>> pngs;
  std::optional<io::PlyData> vertex_kinetics;
};

SurfaceReport surfaceReport(const SurfacePlan& plan, const SurfaceMap& surfaces,
                            const std::optional<oximetry::OcclusionPhases>& phases);

}  // namespace mvhsi::ctl
