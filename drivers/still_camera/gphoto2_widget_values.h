// SPDX-License-Identifier: Apache-2.0
// Reading and writing exposure settings in the forms cameras put in their gphoto2 config widgets: ptp2's
// radio choices ("1/125", "0.3", "30", "bulb"; "f/5.6" or "5.6"; "400", "Auto") and the pentax camlib's text
// widgets (shutter "1/125" as nom/denom, aperture "5.6", camlibs/pentax/library.c). A radio widget snaps to
// its nearest choice in photographic (log) terms; a text widget gets the value written out.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "drivers/transport/gphoto2_camera.h"

namespace mvhsi::drivers {

enum class ExposureSetting { Iso, Shutter, Aperture };

std::string_view toString(ExposureSetting setting);

// Seconds from "1/125", "1/8000", "0.3", "2", "30\"", "2.5s", "13/10"; nullopt for "bulb", "Auto", "".
std::optional<double> parseShutterS(std::string_view text);
// f-number from "5.6", "f/5.6", "F5.6", "f/11"; nullopt otherwise.
std::optional<double> parseAperture(std::string_view text);
// ISO from "400", "ISO 400", "3200"; nullopt for "Auto" and the like.
std::optional<double> parseIso(std::string_view text);
std::optional<double> parseSetting(ExposureSetting setting, std::string_view text);

// Text for a text widget: shutter "1/125" below a second and "nom/10" or "n/1" above (the pentax camlib reads
// "%d/%d"); aperture "5.6", "8"; ISO "400".
std::string formatSetting(ExposureSetting setting, double value);

// The value to write to `widget` for `target`: the nearest parseable choice of a radio or menu widget, the
// clamped step of a range, the formatted text of a text widget. OutOfRange when `target` lies more than a
// third of a stop beyond the lowest or highest choice (or the range); FailedPrecondition for a read-only
// widget or one with no parseable choice.
StatusOr<std::string> widgetValueFor(const GpWidget& widget, ExposureSetting setting, double target);

}  // namespace mvhsi::drivers
