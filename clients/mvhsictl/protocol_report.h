// SPDX-License-Identifier: Apache-2.0
// The report of a protocol run, built from its documents alone (docs/protocols.md, "Report"):
// kinetics.json (per ROI: the StO2 series and the occlusion kinetics) and one self-contained HTML page
// (inline SVG plot with the stages shaded, the kinetics table, planned vs taken captures per stage, the
// prompts and interruptions; no network fetches), plus the plot as sto2.svg.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace mvhsi::ctl {

struct RunReport {
  nlohmann::json kinetics;  // kinetics.json
  std::string html;         // index.html
  std::string svg;          // sto2.svg
};

// `documents`: the run's documents in order, each as stored ({"name", "seq", "time_s", "doc", …}).
RunReport buildRunReport(const std::vector<nlohmann::json>& documents);

}  // namespace mvhsi::ctl
