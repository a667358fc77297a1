// SPDX-License-Identifier: Apache-2.0
// Skin-like patches for the oximetry's accuracy figures on realistic tissue: StO2 0–100 % in 5 %
// steps, 6 tissues per step outside the calibration's prior (skin µs′ and b of Jacques 2013 scaled ×0.75–1.3,
// the bloodless-dermis background, 0–4 % melanin, tHb 25–100 µM), reflectance from the simulator's tissue
// model through the rig's own band weights (SpectralRenderer::integrationGrid), fitted and calibrated as
// `mvhsi oximetry` does. Used by tests/core/oximetry/mismatched_model_test.cpp and
// bench/oximetry/oximetry_accuracy.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/oximetry/calibration.h"
#include "core/oximetry/oximetry.h"
#include "core/spectral/extinction.h"
#include "sim/scene.h"

namespace mvhsi::testing {

struct SkinPassband {
  std::string name;
  bool lctf;  // halogen × LCTF × QE; otherwise the OL490 band × QE
  double fwhm_nm;
};

struct SkinSweepOptions {
  sim::ReflectanceModel tissue = sim::ReflectanceModel::MonteCarlo;
  SkinPassband passband{"lctf", true, 7.0};
  // 0: the rig's photon-limited noise (white at 70 % of full well, shot and read noise in sample and white);
  // > 0: relative Gaussian noise 1/snr per band; infinity: noise free.
  double snr = 0.0;
  int pixels_per_patch = 32 * 32;
  uint64_t seed = 7;
};

struct SkinSweepResult {
  double patch_cal = 0, patch_raw = 0;  // RMSE of the patch medians, fraction
  double pixel_cal = 0;                 // per-pixel RMSE, calibrated
  double pixel_bias = 0;                // mean per-pixel error, calibrated
  double worst_patch_cal = 0;           // largest |error| of a calibrated patch median
  int patches = 0;                      // patches with at least half their pixels fitted (21 × 6 expected)
  std::string bias_by_sto2;             // mean calibrated patch error (pp) at StO2 0, 10, …, 100 %
};

// The default band set of the sweeps.
const std::vector<double>& skinSweepBands();

SkinSweepResult sweepSkinPatches(const SkinSweepOptions& options, const oximetry::OximetryModel& model,
                                 const oximetry::Sto2Calibration& calibration,
                                 const spectral::ExtinctionTable& table);

}  // namespace mvhsi::testing
