// SPDX-License-Identifier: Apache-2.0
// The simulated rig calibrated as a user calibrates a real one — `mvhsi calibrate mono` on the sim's 15 shots
// of the 15 mm board without the tube, then the joint real–virtual calibration of its 15 shots of the 5 mm
// board — for the acceptance tests and report programs that measure with a calibrated rig.
#pragma once

#include <nlohmann/json.hpp>

#include "core/base/status.h"
#include "core/calib/mono_calibration.h"
#include "core/views/rig.h"
#include "core/views/rig_calibration.h"

namespace mvhsi::testing {

struct SimCalibration {
  calib::MonoCalibration mono;
  views::RigCalibration rig;
  nlohmann::json truth;  // the sim's rig truth (sim::rigTruthJson)
};

// Calibrates from the clean renders of `calib_mono` and `calib_stereo` (cached like every render).
StatusOr<SimCalibration> calibrateSimRig();

// The calibrated rig as `mvhsi reconstruct` reads it (written as rig.yml and read back), calibrated once and
// kept in memory and on disk under $MVHSI_BUILD_DIR/test-cache/rig/, keyed on the sources of the renders
// and of the calibration, so every process and program of the build reuses it.
StatusOr<views::Rig> calibratedSimRig();

// Stores `rig` as the cached calibrated rig (for a caller that has just calibrated it).
void rememberCalibratedSimRig(const views::Rig& rig);

}  // namespace mvhsi::testing
