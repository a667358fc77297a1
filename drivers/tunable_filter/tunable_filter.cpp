// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/tunable_filter.h"

#include <fmt/format.h>

namespace mvhsi::drivers {

Status TunableFilter::setInPath(bool in_path) {
  return absl::FailedPreconditionError(
      fmt::format("{} ({}): the filter has no slide; {} the camera's path by hand", info().id, info().backend,
                  in_path ? "mount it in" : "take it out of"));
}

}  // namespace mvhsi::drivers
