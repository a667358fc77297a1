// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <stop_token>
#include <string>
#include <utility>

#include "daemon/devices/operator_action.h"
#include "drivers/common/white_target.h"
#include "drivers/frame_camera/frame_camera.h"
#include "drivers/light_source/light_source.h"
#include "drivers/still_camera/still_camera.h"
#include "drivers/trigger/trigger.h"
#include "drivers/tunable_filter/tunable_filter.h"

namespace mvhsi::daemon {

// The devices a capture uses (null = not configured), as the device manager hands them to the sequencer.
struct RigDevices {
  drivers::StillCamera* dslr = nullptr;
  drivers::FrameCamera* ccd = nullptr;
  drivers::TunableFilter* lctf = nullptr;
  drivers::LightSource* ol490 = nullptr;
  drivers::LightSource* lamp = nullptr;
  // Digital lines for hardware-triggered exposures (sequencer.trigger_line); null without one.
  drivers::Trigger* trigger = nullptr;
  // Puts the white tile (or the scene) under the tube. Null when the rig cannot: white frames then come from
  // a separate reference capture with the tile placed by hand.
  drivers::WhiteTarget* white_target = nullptr;
  // Scene name and time for the manifest (simulated rigs).
  std::function<std::optional<std::pair<std::string, double>>()> scene;
  // Asks the operator at the rig to do `action` (`text` says it for a person) for capture `owner`, calls
  // `announce` with the prompt's id once it is asked, and waits for the acknowledgement (Aborted on
  // `cancel`). Empty where nobody can be asked.
  std::function<Status(const std::string& owner, const OperatorAction& action, const std::string& text,
                       const std::function<void(uint64_t prompt_id)>& announce, std::stop_token cancel)>
      ask_operator;
  // Dark frames need the spectral camera's lens capped: a real camera sees the room, not only the rig's
  // lights (the simulated one sees nothing once they are off).
  bool dark_needs_cap = false;
  // Opens a device that is closed or gone, or says why it cannot now (still initialising in the
  // background). Empty: Device::open().
  std::function<Status(drivers::Device&)> reopen;
  std::string rig_name, config_sha256;
};

}  // namespace mvhsi::daemon
