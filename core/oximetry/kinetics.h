// SPDX-License-Identifier: Apache-2.0
// Occlusion kinetics of one region's StO2 time series, as vascular-occlusion-test studies report them:
// baseline, desaturation during the occlusion, reactive hyperaemia and recovery after the cuff's release.
// Times are protocol time (s, pauses excluded); StO2 in percent. Each figure is empty when the series
// does not hold what it needs (e.g. no sample before the occlusion).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

namespace mvhsi::oximetry {

struct StO2Sample {
  double t_s = 0;
  double sto2_pct = 0;
};

// The protocol's phases on its time axis: baseline before occlusion_start_s, occlusion until release_s,
// reperfusion after it.
struct OcclusionPhases {
  double occlusion_start_s = 0;
  double release_s = 0;
};

struct OcclusionKinetics {
  int samples = 0;
  std::optional<double> baseline_pct;                    // mean before the occlusion
  std::optional<double> desaturation_slope_pct_per_min;  // least squares over the occlusion (negative)
  std::optional<double> nadir_pct, time_to_nadir_s;      // lowest during the occlusion; from its start
  std::optional<double> reperfusion_slope_pct_per_min;   // least squares from the nadir to the peak
  std::optional<double> peak_pct, time_to_peak_s;        // highest after release; from the release
  std::optional<double> overshoot_pct;                   // peak − baseline
  // From the release until StO2 first regains 50 % / 95 % of the fall from baseline to nadir (linear
  // interpolation between samples).
  std::optional<double> time_to_50pct_recovery_s, time_to_95pct_recovery_s;
  std::optional<double> ischaemic_area_pct_s;   // ∫ (baseline − StO2) dt over the occlusion (trapezoids)
  std::optional<double> hyperaemic_area_pct_s;  // ∫ max(0, StO2 − baseline) dt after the release
};

// `samples` in time order.
OcclusionKinetics occlusionKinetics(const std::vector<StO2Sample>& samples, const OcclusionPhases& phases);

// One figure of OcclusionKinetics with its key (units in the name); the table lists every figure in the order
// toJson writes them, so per-ROI and per-vertex outputs share their names.
struct KineticsFigure {
  const char* key;
  std::optional<double> OcclusionKinetics::*value;
};
const std::vector<KineticsFigure>& kineticsFigures();

// Keys with units in their names ("baseline_sto2_pct", "time_to_peak_s", …); empty figures are null.
nlohmann::json toJson(const OcclusionKinetics& k);

}  // namespace mvhsi::oximetry
