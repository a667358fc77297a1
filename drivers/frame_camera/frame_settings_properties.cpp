// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/frame_settings_properties.h"

#include <memory>

namespace mvhsi::drivers {

std::string_view triggerModeName(TriggerMode mode) {
  switch (mode) {
    case TriggerMode::Software:
      return "software";
    case TriggerMode::Hardware:
      return "hardware";
    case TriggerMode::FreeRun:
      return "free_run";
  }
  return "?";
}

std::optional<TriggerMode> parseTriggerMode(std::string_view name) {
  for (TriggerMode m : {TriggerMode::Software, TriggerMode::Hardware, TriggerMode::FreeRun})
    if (triggerModeName(m) == name) return m;
  return std::nullopt;
}

void addFrameSettingsProperties(PropertySet& p, FrameSettingsAccess access) {
  auto a = std::make_shared<FrameSettingsAccess>(std::move(access));
  auto change = [a](const std::function<void(FrameSettings&)>& edit) {
    FrameSettings s = a->current();
    edit(s);
    return a->apply(s);
  };
  p.add(
      {.name = "exposure_s",
       .type = PropertyType::Double,
       .unit = "s",
       .description = "exposure time",
       .min = 0.0},
      [a] { return PropertyValue(a->current().exposure_s); },
      [change](const PropertyValue& v) {
        return change([&](FrameSettings& s) { s.exposure_s = std::get<double>(v); });
      });
  p.add(
      {.name = "gain",
       .type = PropertyType::Double,
       .description = "analogue gain (linear, 1 = unity)",
       .min = 0.0},
      [a] { return PropertyValue(a->current().gain); },
      [change](const PropertyValue& v) {
        return change([&](FrameSettings& s) { s.gain = std::get<double>(v); });
      });
  p.add(
      {.name = "binning",
       .type = PropertyType::Int,
       .description = "square binning: 1, 2, 4 or 8",
       .min = 1.0,
       .max = 8.0},
      [a] { return PropertyValue(int64_t(a->current().binning)); },
      [change](const PropertyValue& v) {
        return change([&](FrameSettings& s) { s.binning = int(std::get<int64_t>(v)); });
      });
  p.add(
      {.name = "bit_depth",
       .type = PropertyType::Int,
       .unit = "bit",
       .description = "significant bits per pixel (8, 12 or 16, as the camera offers)",
       .min = 8.0,
       .max = 16.0},
      [a] { return PropertyValue(int64_t(a->current().bit_depth)); },
      [change](const PropertyValue& v) {
        return change([&](FrameSettings& s) { s.bit_depth = int(std::get<int64_t>(v)); });
      });
  std::vector<std::string> modes;
  for (TriggerMode m : a->trigger_modes) modes.emplace_back(triggerModeName(m));
  p.add(
      {.name = "trigger_mode",
       .type = PropertyType::String,
       .description = "what starts a frame",
       .allowed_values = modes},
      [a] { return PropertyValue(std::string(triggerModeName(a->current().trigger))); },
      [change](const PropertyValue& v) {
        const auto mode = parseTriggerMode(std::get<std::string>(v));
        return change([&](FrameSettings& s) { s.trigger = mode.value_or(s.trigger); });
      });
  const char* names[4] = {"roi_x", "roi_y", "roi_width", "roi_height"};
  for (int i = 0; i < 4; ++i)
    p.add(
        {.name = names[i],
         .type = PropertyType::Int,
         .unit = "px",
         .description = "region of interest in unbinned sensor pixels (0 width/height = full sensor)",
         .min = 0.0},
        [a, i] {
          const cv::Rect r = a->current().roi;
          const int values[4] = {r.x, r.y, r.width, r.height};
          return PropertyValue(int64_t(values[i]));
        },
        [change, i](const PropertyValue& v) {
          return change([&](FrameSettings& s) {
            int* fields[4] = {&s.roi.x, &s.roi.y, &s.roi.width, &s.roi.height};
            *fields[i] = int(std::get<int64_t>(v));
          });
        });
}

}  // namespace mvhsi::drivers
