// SPDX-License-Identifier: Apache-2.0
// The FrameSettings properties a hardware frame camera publishes (exposure_s, gain, binning, bit_depth,
// trigger_mode, roi_*), each read from the backend's cached settings and written through one setter that
// takes the whole changed FrameSettings. Limits that are learned from the camera at open() are checked by
// that setter (configure()), not fixed in the descriptors, so they can never be stale.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/common/property.h"
#include "drivers/frame_camera/frame_camera.h"

namespace mvhsi::drivers {

std::string_view triggerModeName(TriggerMode mode);  // "software", "hardware", "free_run"
std::optional<TriggerMode> parseTriggerMode(std::string_view name);

struct FrameSettingsAccess {
  std::function<FrameSettings()> current;
  std::function<Status(const FrameSettings&)> apply;
  std::vector<TriggerMode> trigger_modes;  // the ones the backend can do
};

void addFrameSettingsProperties(PropertySet& properties, FrameSettingsAccess access);

}  // namespace mvhsi::drivers
