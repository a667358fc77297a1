// SPDX-License-Identifier: Apache-2.0
#include "drivers/still_camera/gphoto2_widget_values.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

namespace mvhsi::drivers {

std::string_view toString(ExposureSetting setting) {
  switch (setting) {
    case ExposureSetting::Iso:
      return "ISO";
    case ExposureSetting::Shutter:
      return "shutter";
    case ExposureSetting::Aperture:
      return "aperture";
  }
  return "?";
}

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

// A positive decimal number taking all of `s`.
std::optional<double> number(std::string_view s) {
  s = trim(s);
  double v = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || !(v > 0) || !std::isfinite(v)) return std::nullopt;
  return v;
}

bool startsWithNoCase(std::string_view s, std::string_view prefix) {
  if (s.size() < prefix.size()) return false;
  for (size_t i = 0; i < prefix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(s[i])) != prefix[i]) return false;
  return true;
}

// Distance in stops (log2 of exposure); beyond a third of a stop past the camera's extremes is out of range.
double stops(ExposureSetting setting, double a, double b) {
  const double ratio = std::abs(std::log2(a / b));
  return setting == ExposureSetting::Aperture ? 2 * ratio : ratio;  // one stop of aperture is √2 in f-number
}

}  // namespace

std::optional<double> parseShutterS(std::string_view text) {
  std::string_view s = trim(text);
  if (!s.empty() && (s.back() == '"' || s.back() == 's')) s.remove_suffix(1);
  const size_t slash = s.find('/');
  if (slash == std::string_view::npos) return number(s);
  const auto nom = number(s.substr(0, slash));
  const auto denom = number(s.substr(slash + 1));
  if (!nom || !denom) return std::nullopt;
  return *nom / *denom;
}

std::optional<double> parseAperture(std::string_view text) {
  std::string_view s = trim(text);
  if (startsWithNoCase(s, "f/"))
    s.remove_prefix(2);
  else if (startsWithNoCase(s, "f"))
    s.remove_prefix(1);
  return number(s);
}

std::optional<double> parseIso(std::string_view text) {
  std::string_view s = trim(text);
  if (startsWithNoCase(s, "iso")) s.remove_prefix(3);
  const auto v = number(s);
  if (!v || *v != std::floor(*v)) return std::nullopt;
  return v;
}

std::optional<double> parseSetting(ExposureSetting setting, std::string_view text) {
  switch (setting) {
    case ExposureSetting::Iso:
      return parseIso(text);
    case ExposureSetting::Shutter:
      return parseShutterS(text);
    case ExposureSetting::Aperture:
      return parseAperture(text);
  }
  return std::nullopt;
}

std::string formatSetting(ExposureSetting setting, double value) {
  switch (setting) {
    case ExposureSetting::Iso:
      return fmt::format("{}", std::lround(value));
    case ExposureSetting::Aperture:
      return fmt::format("{:g}", std::round(value * 10) / 10);
    case ExposureSetting::Shutter: {
      if (value < 1.0) return fmt::format("1/{}", std::lround(1.0 / value));
      const long tenths = std::lround(value * 10);
      return tenths % 10 == 0 ? fmt::format("{}/1", tenths / 10) : fmt::format("{}/10", tenths);
    }
  }
  return {};
}

StatusOr<std::string> widgetValueFor(const GpWidget& w, ExposureSetting setting, double target) {
  if (w.read_only)
    return absl::FailedPreconditionError(
        fmt::format("widget '{}' is read-only (the camera's mode dial may fix the {}: use M)", w.name,
                    toString(setting)));
  if (!(target > 0))
    return absl::OutOfRangeError(fmt::format("{} must be positive, got {}", toString(setting), target));
  switch (w.type) {
    case GpWidgetType::Text:
      return formatSetting(setting, target);
    case GpWidgetType::Range: {
      const double margin = std::pow(2.0, setting == ExposureSetting::Aperture ? 1.0 / 6 : 1.0 / 3);
      if (target < w.min / margin || target > w.max * margin)
        return absl::OutOfRangeError(fmt::format("{} {:g} outside the camera's [{:g}, {:g}]",
                                                 toString(setting), target, w.min, w.max));
      double v = std::clamp(target, double(w.min), double(w.max));
      if (w.step > 0) v = w.min + std::round((v - w.min) / w.step) * w.step;
      return fmt::format("{:g}", v);
    }
    case GpWidgetType::Radio:
    case GpWidgetType::Menu: {
      const std::string* best = nullptr;
      double best_distance = 0, lo = 0, hi = 0;
      for (const std::string& c : w.choices) {
        const auto v = parseSetting(setting, c);
        if (!v) continue;
        lo = best ? std::min(lo, *v) : *v;
        hi = best ? std::max(hi, *v) : *v;
        const double d = stops(setting, *v, target);
        if (!best || d < best_distance) best = &c, best_distance = d;
      }
      if (!best)
        return absl::FailedPreconditionError(
            fmt::format("widget '{}' offers no {} value this driver can read ({})", w.name, toString(setting),
                        fmt::join(w.choices, ", ")));
      const bool below = target < lo && stops(setting, lo, target) > 1.0 / 3 + 1e-9;
      const bool above = target > hi && stops(setting, hi, target) > 1.0 / 3 + 1e-9;
      if (below || above)
        return absl::OutOfRangeError(fmt::format("{} {:g} outside what the camera offers ({:g} … {:g})",
                                                 toString(setting), target, lo, hi));
      return *best;
    }
    default:
      return absl::FailedPreconditionError(
          fmt::format("widget '{}' cannot hold a {} (it is not a text, radio, menu or range)", w.name,
                      toString(setting)));
  }
}

}  // namespace mvhsi::drivers
