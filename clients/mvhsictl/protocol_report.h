// SPDX-License-Identifier: Apache-2.0
// The report of a protocol run, built from its documents (docs/protocols.md, "Report"): kinetics.json (per
// ROI: the StO2 series and the occlusion kinetics; per 3-D vertex: their distribution) and one
// self-contained HTML page (inline SVG plot with the stages shaded, the kinetics table, 3-D snapshots as
// data: URIs, planned vs taken captures per stage, the prompts and interruptions; no network fetches), plus
// the plot as sto2.svg, the snapshots as PNG files and the per-vertex kinetics as a PLY mesh.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "protocol_surfaces.h"

namespace mvhsi::ctl {

struct RunReport {
  nlohmann::json kinetics;                                // kinetics.json
  std::string html;                                       // index.html
  std::string svg;                                        // sto2.svg
  std::vector<std::pair<std::string, std::string>> pngs;  // file name, PNG bytes (the 3-D snapshots)
  std::optional<io::PlyData> vertex_kinetics;             // vertex_kinetics.ply
};

// `documents`: the run's documents in order, each as stored ({"name", "seq", "time_s", "doc", …}).
// `surfaces`: the downloaded surfaces of the captures surfacePlan(documents) lists, by capture id (those
// missing are left out of the 3-D part).
// The captures with a surface and the snapshots' choice, for the caller to know what to download.
SurfacePlan runSurfacePlan(const std::vector<nlohmann::json>& documents);

RunReport buildRunReport(const std::vector<nlohmann::json>& documents, const SurfaceMap& surfaces = {});

}  // namespace mvhsi::ctl
