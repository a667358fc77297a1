// SPDX-License-Identifier: Apache-2.0
#include "daemon/sequencer/step_files.h"

#include <fmt/format.h>

#include <cmath>

namespace mvhsi::daemon {

std::string nmLabel(double nm) {
  return std::abs(nm - std::round(nm)) < 1e-9 ? fmt::format("{:.0f}", nm) : fmt::format("{:g}", nm);
}

std::string stepFile(StepKind kind, int band, double nm) {
  switch (kind) {
    case StepKind::Dslr:
      return "dslr/multiview.tiff";
    case StepKind::Band:
      return fmt::format("spectral/band_{:02}_{}nm.tiff", band, nmLabel(nm));
    case StepKind::White:
      return fmt::format("reference/white_{:02}_{}nm.tiff", band, nmLabel(nm));
    case StepKind::Dark:
      return fmt::format("reference/dark_{:02}_{}nm.tiff", band, nmLabel(nm));
  }
  return "";
}

}  // namespace mvhsi::daemon
