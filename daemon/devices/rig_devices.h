// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <utility>

#include "drivers/common/white_target.h"
#include "drivers/frame_camera/frame_camera.h"
#include "drivers/light_source/light_source.h"
#include "drivers/still_camera/still_camera.h"
#include "drivers/tunable_filter/tunable_filter.h"

namespace mvhsi::daemon {

// The devices a capture uses (null = not configured), as the device manager hands them to the sequencer.
struct RigDevices {
  drivers::StillCamera* dslr = nullptr;
  drivers::FrameCamera* ccd = nullptr;
  drivers::TunableFilter* lctf = nullptr;
  drivers::LightSource* ol490 = nullptr;
  drivers::LightSource* lamp = nullptr;
  // Puts the white tile (or the scene) under the tube. Null when the rig cannot: white frames then come from
  // a separate reference capture with the tile placed by hand.
  drivers::WhiteTarget* white_target = nullptr;
  // Scene name and time for the manifest (simulated rigs).
  std::function<std::optional<std::pair<std::string, double>>()> scene;
  std::string rig_name, config_sha256;
};

}  // namespace mvhsi::daemon
