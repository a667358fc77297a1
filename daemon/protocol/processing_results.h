// SPDX-License-Identifier: Apache-2.0
// A run's view of one capture's processing results (processed/results.json, schema mvhsi.results/1): StO2
// and tHb per region of interest — "valid" (the whole valid region), "tissue" (the oximetry's tissue mask,
// when results.json has it) and the protocol's rois — and the 3-D figures when a surface was fused. This is
// what event_update documents carry (docs/protocols.md).
#pragma once

#include <nlohmann/json.hpp>

#include "daemon/protocol/protocol.h"

namespace mvhsi::daemon::protocol {

// {"rois": {"valid": {…}, "tissue": {…}, "<name>": {…}}, "surface": {…} | null, "registration": {…} | null}.
// Each ROI: sto2_mean, sto2_median, sto2_sd (fractions 0–1), thb_mean_uM_cm, pixels, valid_pixels, and, with
// a surface, points, valid_points, sto2_mean_points, sto2_sd_points. Missing or non-finite values are null.
nlohmann::json roiSummary(const nlohmann::json& results);

// The regions file processing reads (`mvhsi fuse --regions`): {"regions": [{name, frame, polygon}, …]}.
nlohmann::json regionsFile(const std::vector<Roi>& rois);

}  // namespace mvhsi::daemon::protocol
