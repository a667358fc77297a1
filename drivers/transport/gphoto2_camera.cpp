// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/gphoto2_camera.h"

#include <fmt/format.h>

namespace mvhsi::drivers {

StatusOr<GpConnection> resolveConnection(const GpConnection& want, const std::vector<GpDetected>& detected) {
  if (!want.model.empty() && !want.port.empty()) return want;
  std::vector<GpDetected> found;
  for (const GpDetected& d : detected)
    if ((want.model.empty() || d.model == want.model) && (want.port.empty() || d.port == want.port))
      found.push_back(d);
  if (found.empty()) {
    std::string seen;
    for (const auto& d : detected)
      seen += fmt::format("{}{} at {}", seen.empty() ? "" : "; ", d.model, d.port);
    return absl::UnavailableError(fmt::format(
        "no camera{}{} found by autodetect ({}; is it on, in PTP mode or the camlib's USB mode, and not "
        "mounted "
        "as a disk? a camera autodetect does not know, like the Pentax K-x, needs both camera and port)",
        want.model.empty() ? "" : " " + want.model, want.port.empty() ? "" : " at " + want.port,
        seen.empty() ? "it found none" : "it found: " + seen));
  }
  if (found.size() > 1) {
    std::string list;
    for (const auto& d : found) list += fmt::format("{}{} at {}", list.empty() ? "" : "; ", d.model, d.port);
    return absl::FailedPreconditionError(
        fmt::format("{} cameras found ({}): name one by camera and port", found.size(), list));
  }
  return GpConnection{found.front().model, found.front().port};
}

}  // namespace mvhsi::drivers
