// SPDX-License-Identifier: Apache-2.0
// How a capture names its steps' files and wavelengths (docs/daemon.md, capture layout).
#pragma once

#include <string>

#include "daemon/sequencer/sequencer.h"

namespace mvhsi::daemon {

// "560" for a whole number of nm, "576.5" otherwise.
std::string nmLabel(double nm);
// The step's file relative to the capture directory: dslr/multiview.tiff, spectral/band_01_560nm.tiff,
// reference/white_01_560nm.tiff, reference/dark_01_560nm.tiff.
std::string stepFile(StepKind kind, int band, double nm);

}  // namespace mvhsi::daemon
