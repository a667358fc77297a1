// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/aravis_settings.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

namespace mvhsi::drivers::aravis {

namespace {
using Code = absl::StatusCode;

bool contains(const std::vector<std::string>& v, std::string_view s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

// Sets an enumeration only when the camera has it (optional SFNC features).
Status setIfPresent(Features& f, std::string_view name, std::string_view entry) {
  if (!f.has(name) || !f.hasEnumEntry(name, entry)) return OkStatus();
  return f.setEnum(name, entry);
}

double linearFromFeature(double value, GainScale scale, const CameraLimits& l, double raw_per_unit) {
  if (l.gain_feature == "GainRaw") return 1.0 + (value - double(l.gain_raw_min)) / raw_per_unit;
  return scale == GainScale::Decibel ? std::pow(10.0, value / 20.0) : value;
}

Status writeGain(Features& f, const CameraLimits& l, const SettingsOptions& o, double gain) {
  if (l.gain_feature.empty()) return OkStatus();
  if (l.gain_feature == "GainRaw")
    return f.setInt("GainRaw", l.gain_raw_min + std::llround((gain - 1.0) * o.gain_raw_per_unit));
  const double value = o.gain_scale == GainScale::Decibel ? 20.0 * std::log10(gain) : gain;
  if (f.has("GainSelector")) MVHSI_RETURN_IF_ERROR(setIfPresent(f, "GainSelector", "All"));
  return f.setFloat("Gain", value);
}

StatusOr<double> readGain(const Features& f, const CameraLimits& l, const SettingsOptions& o) {
  if (l.gain_feature.empty()) return 1.0;
  if (l.gain_feature == "GainRaw") {
    MVHSI_ASSIGN_OR_RETURN(const int64_t raw, f.getInt("GainRaw"));
    return linearFromFeature(double(raw), o.gain_scale, l, o.gain_raw_per_unit);
  }
  MVHSI_ASSIGN_OR_RETURN(const double v, f.getFloat("Gain"));
  return linearFromFeature(v, o.gain_scale, l, o.gain_raw_per_unit);
}

int64_t roundDown(int64_t value, int64_t step) { return value - value % std::max<int64_t>(1, step); }

// The ROI in the camera's (binned) pixels, snapped to its increments; writes offsets 0 first so the new
// size is always in range.
Status writeRegion(Features& f, const CameraLimits& l, const FrameSettings& s) {
  const int b = s.binning;
  const cv::Rect roi = s.roi.empty() ? cv::Rect(0, 0, l.sensor.width, l.sensor.height) : s.roi;
  const bool offsets = f.has("OffsetX") && f.has("OffsetY");
  if (offsets) {
    MVHSI_RETURN_IF_ERROR(f.setInt("OffsetX", 0));
    MVHSI_RETURN_IF_ERROR(f.setInt("OffsetY", 0));
  }
  MVHSI_ASSIGN_OR_RETURN(const Bounds<int64_t> wb, f.intBounds("Width"));
  MVHSI_ASSIGN_OR_RETURN(const Bounds<int64_t> hb, f.intBounds("Height"));
  const int64_t w = std::clamp(roundDown(roi.width / b, f.intIncrement("Width")), wb.min, wb.max);
  const int64_t h = std::clamp(roundDown(roi.height / b, f.intIncrement("Height")), hb.min, hb.max);
  MVHSI_RETURN_IF_ERROR(f.setInt("Width", w));
  MVHSI_RETURN_IF_ERROR(f.setInt("Height", h));
  if (offsets) {
    MVHSI_RETURN_IF_ERROR(f.setInt("OffsetX", roundDown(roi.x / b, f.intIncrement("OffsetX"))));
    MVHSI_RETURN_IF_ERROR(f.setInt("OffsetY", roundDown(roi.y / b, f.intIncrement("OffsetY"))));
  } else if (roi.x != 0 || roi.y != 0) {
    return absl::OutOfRangeError(
        fmt::format("ROI offset {},{} requested but the camera has no OffsetX/OffsetY", roi.x, roi.y));
  }
  return OkStatus();
}

StatusOr<cv::Rect> readRegion(const Features& f, const CameraLimits& l, int binning) {
  int64_t x = 0, y = 0;
  if (f.has("OffsetX") && f.has("OffsetY")) {
    MVHSI_ASSIGN_OR_RETURN(x, f.getInt("OffsetX"));
    MVHSI_ASSIGN_OR_RETURN(y, f.getInt("OffsetY"));
  }
  MVHSI_ASSIGN_OR_RETURN(const int64_t w, f.getInt("Width"));
  MVHSI_ASSIGN_OR_RETURN(const int64_t h, f.getInt("Height"));
  const cv::Rect roi(int(x * binning), int(y * binning), int(w * binning), int(h * binning));
  // The whole sensor (up to what binning cuts off) is reported as "no ROI", like the simulated camera.
  if (roi.x == 0 && roi.y == 0 && l.sensor.width - roi.width < binning &&
      l.sensor.height - roi.height < binning)
    return cv::Rect();
  return roi;
}

Status writeTriggerDelay(Features& f, const CameraLimits& l, double delay_s) {
  if (l.trigger_delay_feature.empty()) {
    if (delay_s == 0) return OkStatus();
    return absl::OutOfRangeError(
        fmt::format("trigger delay {} s asked for but the camera has no TriggerDelay feature", delay_s));
  }
  return f.setFloat(l.trigger_delay_feature, delay_s * 1e6);
}

Status writeTrigger(Features& f, const CameraLimits& l, const SettingsOptions& o, const FrameSettings& s) {
  if (!f.has("TriggerMode")) {
    if (s.trigger == TriggerMode::FreeRun) return OkStatus();
    return absl::OutOfRangeError("the camera has no TriggerMode feature: only free_run is possible");
  }
  MVHSI_RETURN_IF_ERROR(setIfPresent(f, "TriggerSelector", "FrameStart"));
  if (s.trigger == TriggerMode::FreeRun) return f.setEnum("TriggerMode", "Off");
  const std::string line = s.trigger_line.empty() ? o.trigger_line : s.trigger_line;
  const std::string source = s.trigger == TriggerMode::Software ? "Software" : line;
  if (!contains(l.trigger_sources, source))
    return absl::OutOfRangeError(fmt::format("TriggerSource '{}' is not one of the camera's: {}", source,
                                             fmt::join(l.trigger_sources, ", ")));
  MVHSI_RETURN_IF_ERROR(f.setEnum("TriggerSource", source));
  if (s.trigger == TriggerMode::Hardware) {
    const std::string_view activation = genicamName(s.trigger_activation);
    if (f.has("TriggerActivation")) {
      if (!f.hasEnumEntry("TriggerActivation", activation))
        return absl::OutOfRangeError(fmt::format("TriggerActivation '{}' is not one of the camera's: {}",
                                                 activation,
                                                 fmt::join(f.enumEntries("TriggerActivation"), ", ")));
      MVHSI_RETURN_IF_ERROR(f.setEnum("TriggerActivation", activation));
    } else if (s.trigger_activation != TriggerActivation::RisingEdge) {
      return absl::OutOfRangeError(
          fmt::format("TriggerActivation '{}' asked for but the camera has no such feature", activation));
    }
  }
  MVHSI_RETURN_IF_ERROR(writeTriggerDelay(f, l, s.trigger == TriggerMode::Hardware ? s.trigger_delay_s : 0));
  return f.setEnum("TriggerMode", "On");
}

Status validate(const CameraLimits& l, const FrameSettings& s) {
  if (!(s.exposure_s >= l.min_exposure_s && s.exposure_s <= l.max_exposure_s))
    return absl::OutOfRangeError(fmt::format("exposure {} s outside the camera's range [{}, {}] s",
                                             s.exposure_s, l.min_exposure_s, l.max_exposure_s));
  if (!(s.gain >= l.min_gain - 1e-9 && s.gain <= l.max_gain + 1e-9))
    return absl::OutOfRangeError(
        fmt::format("gain {} outside the camera's range [{:.4g}, {:.4g}]", s.gain, l.min_gain, l.max_gain));
  if (s.binning != 1 && s.binning != 2 && s.binning != 4 && s.binning != 8)
    return absl::InvalidArgumentError(fmt::format("binning {} not supported (use 1, 2, 4 or 8)", s.binning));
  if (s.binning > 1 && (!l.has_binning || s.binning > l.max_binning))
    return absl::OutOfRangeError(fmt::format("binning {} exceeds the camera's maximum {}", s.binning,
                                             l.has_binning ? l.max_binning : 1));
  if (std::find(l.bit_depths.begin(), l.bit_depths.end(), s.bit_depth) == l.bit_depths.end())
    return absl::OutOfRangeError(fmt::format("no {}-bit monochrome pixel format (the camera offers: {})",
                                             s.bit_depth, fmt::join(l.pixel_formats, ", ")));
  const cv::Rect sensor(0, 0, l.sensor.width, l.sensor.height);
  if (!s.roi.empty() && (s.roi & sensor) != s.roi)
    return absl::OutOfRangeError(fmt::format("ROI {}x{}+{}+{} lies outside the {}x{} sensor", s.roi.width,
                                             s.roi.height, s.roi.x, s.roi.y, sensor.width, sensor.height));
  if (!s.roi.empty() && (s.roi.width < s.binning || s.roi.height < s.binning))
    return absl::InvalidArgumentError(
        fmt::format("ROI smaller than one {}x{} binned pixel", s.binning, s.binning));
  if (!(s.trigger_delay_s >= 0) || s.trigger_delay_s > l.max_trigger_delay_s)
    return absl::OutOfRangeError(fmt::format("trigger delay {} s outside the camera's range [0, {}] s",
                                             s.trigger_delay_s, l.max_trigger_delay_s));
  if (s.trigger == TriggerMode::Software && !l.software_trigger)
    return absl::OutOfRangeError(
        "the camera has no software trigger (TriggerSoftware / TriggerSource Software)");
  return OkStatus();
}
}  // namespace

Status resetCamera(Features& f) {
  if (f.has("AcquisitionStop")) MVHSI_RETURN_IF_ERROR(f.execute("AcquisitionStop"));
  if (f.has("TriggerSelector")) {
    for (const std::string& selector : f.enumEntries("TriggerSelector")) {
      MVHSI_RETURN_IF_ERROR(f.setEnum("TriggerSelector", selector));
      if (f.has("TriggerMode")) MVHSI_RETURN_IF_ERROR(f.setEnum("TriggerMode", "Off"));
    }
  } else if (f.has("TriggerMode")) {
    MVHSI_RETURN_IF_ERROR(f.setEnum("TriggerMode", "Off"));
  }
  MVHSI_RETURN_IF_ERROR(setIfPresent(f, "AcquisitionMode", "Continuous"));
  MVHSI_RETURN_IF_ERROR(setIfPresent(f, "ExposureMode", "Timed"));
  MVHSI_RETURN_IF_ERROR(setIfPresent(f, "ExposureAuto", "Off"));
  MVHSI_RETURN_IF_ERROR(setIfPresent(f, "GainAuto", "Off"));
  return OkStatus();
}

StatusOr<CameraLimits> readLimits(const Features& f, const SettingsOptions& o) {
  CameraLimits l;
  if (f.has("SensorWidth") && f.has("SensorHeight")) {
    MVHSI_ASSIGN_OR_RETURN(const int64_t w, f.getInt("SensorWidth"));
    MVHSI_ASSIGN_OR_RETURN(const int64_t h, f.getInt("SensorHeight"));
    l.sensor = cv::Size(int(w), int(h));
  } else {
    MVHSI_ASSIGN_OR_RETURN(const Bounds<int64_t> wb, f.intBounds("Width"));
    MVHSI_ASSIGN_OR_RETURN(const Bounds<int64_t> hb, f.intBounds("Height"));
    l.sensor = cv::Size(int(wb.max), int(hb.max));
  }
  const auto exposure = f.firstOf({"ExposureTime", "ExposureTimeAbs"});
  if (!exposure) return absl::UnimplementedError("the camera has neither ExposureTime nor ExposureTimeAbs");
  l.exposure_feature = *exposure;
  MVHSI_ASSIGN_OR_RETURN(const Bounds<double> eb, f.floatBounds(*exposure));
  l.min_exposure_s = eb.min * 1e-6;
  l.max_exposure_s = eb.max * 1e-6;
  l.gain_feature = f.firstOf({"Gain", "GainRaw"}).value_or("");
  if (l.gain_feature == "GainRaw") {
    MVHSI_ASSIGN_OR_RETURN(const Bounds<int64_t> gb, f.intBounds("GainRaw"));
    l.gain_raw_min = gb.min;
    l.min_gain = 1.0;
    l.max_gain = 1.0 + double(gb.max - gb.min) / o.gain_raw_per_unit;
  } else if (l.gain_feature == "Gain") {
    MVHSI_ASSIGN_OR_RETURN(const Bounds<double> gb, f.floatBounds("Gain"));
    l.min_gain = linearFromFeature(gb.min, o.gain_scale, l, o.gain_raw_per_unit);
    l.max_gain = linearFromFeature(gb.max, o.gain_scale, l, o.gain_raw_per_unit);
  }
  l.has_binning = f.has("BinningHorizontal") && f.has("BinningVertical");
  if (l.has_binning) {
    MVHSI_ASSIGN_OR_RETURN(const Bounds<int64_t> bh, f.intBounds("BinningHorizontal"));
    MVHSI_ASSIGN_OR_RETURN(const Bounds<int64_t> bv, f.intBounds("BinningVertical"));
    l.max_binning = int(std::min(bh.max, bv.max));
  }
  l.pixel_formats = f.enumEntries("PixelFormat");
  for (int depth : {8, 12, 16})
    for (MonoFormat m : monoFormatsFor(depth))
      if (contains(l.pixel_formats, monoFormatName(m))) {
        l.bit_depths.push_back(depth);
        break;
      }
  l.trigger_sources = f.enumEntries("TriggerSource");
  l.software_trigger = f.has("TriggerSoftware") && contains(l.trigger_sources, "Software");
  for (const std::string& entry : f.enumEntries("TriggerActivation"))
    if (auto a = parseGenicamActivation(entry)) l.trigger_activations.push_back(*a);
  if (!f.has("TriggerActivation")) l.trigger_activations = {TriggerActivation::RisingEdge};
  l.trigger_delay_feature = f.firstOf({"TriggerDelay", "TriggerDelayAbs"}).value_or("");
  if (!l.trigger_delay_feature.empty()) {
    MVHSI_ASSIGN_OR_RETURN(const Bounds<double> db, f.floatBounds(l.trigger_delay_feature));
    l.max_trigger_delay_s = db.max * 1e-6;
  }
  return l;
}

FrameCameraCapabilities capabilitiesOf(const CameraLimits& l) {
  FrameCameraCapabilities c;
  if (l.software_trigger) c.trigger_modes.push_back(TriggerMode::Software);
  for (const std::string& source : l.trigger_sources)
    if (source != "Software") c.trigger_lines.push_back(source);
  if (!c.trigger_lines.empty()) c.trigger_modes.push_back(TriggerMode::Hardware);
  c.trigger_modes.push_back(TriggerMode::FreeRun);
  c.trigger_activations = l.trigger_activations;
  c.bit_depths = l.bit_depths;
  for (int b : {1, 2, 4, 8})
    if (b == 1 || (l.has_binning && b <= l.max_binning)) c.binning.push_back(b);
  for (int depth : l.bit_depths)
    c.pixel_formats.push_back(depth == 8    ? PixelFormat::Mono8
                              : depth == 12 ? PixelFormat::Mono12
                                            : PixelFormat::Mono16);
  c.min_exposure_s = l.min_exposure_s;
  c.max_exposure_s = l.max_exposure_s;
  c.max_gain = l.max_gain;
  c.max_trigger_delay_s = l.max_trigger_delay_s;
  c.exposure_end = false;  // GenICam ExposureEnd events are not subscribed to
  return c;
}

std::string_view genicamName(TriggerActivation a) {
  switch (a) {
    case TriggerActivation::RisingEdge:
      return "RisingEdge";
    case TriggerActivation::FallingEdge:
      return "FallingEdge";
    case TriggerActivation::LevelHigh:
      return "LevelHigh";
    case TriggerActivation::LevelLow:
      return "LevelLow";
  }
  return "RisingEdge";
}

std::optional<TriggerActivation> parseGenicamActivation(std::string_view name) {
  for (TriggerActivation a : {TriggerActivation::RisingEdge, TriggerActivation::FallingEdge,
                              TriggerActivation::LevelHigh, TriggerActivation::LevelLow})
    if (genicamName(a) == name) return a;
  return std::nullopt;
}

StatusOr<FrameSettings> applySettings(Features& f, const CameraLimits& l, const SettingsOptions& o,
                                      const FrameSettings& wanted) {
  MVHSI_RETURN_IF_ERROR(validate(l, wanted));
  for (MonoFormat m : monoFormatsFor(wanted.bit_depth))
    if (contains(l.pixel_formats, monoFormatName(m))) {
      MVHSI_RETURN_IF_ERROR(f.setEnum("PixelFormat", monoFormatName(m)));
      break;
    }
  if (l.has_binning) {
    MVHSI_RETURN_IF_ERROR(f.setInt("BinningHorizontal", wanted.binning));
    MVHSI_RETURN_IF_ERROR(f.setInt("BinningVertical", wanted.binning));
  }
  MVHSI_RETURN_IF_ERROR(writeRegion(f, l, wanted));
  MVHSI_RETURN_IF_ERROR(f.setFloat(l.exposure_feature, wanted.exposure_s * 1e6));
  MVHSI_RETURN_IF_ERROR(writeGain(f, l, o, wanted.gain));
  MVHSI_RETURN_IF_ERROR(writeTrigger(f, l, o, wanted));
  if (o.frame_rate_hz > 0 && f.has("AcquisitionFrameRate")) {
    if (f.has("AcquisitionFrameRateEnable"))
      MVHSI_RETURN_IF_ERROR(f.setFromString("AcquisitionFrameRateEnable", "true"));
    MVHSI_RETURN_IF_ERROR(f.setFloat("AcquisitionFrameRate", o.frame_rate_hz));
  }

  FrameSettings applied = wanted;
  MVHSI_ASSIGN_OR_RETURN(const double exposure_us, f.getFloat(l.exposure_feature));
  applied.exposure_s = exposure_us * 1e-6;
  MVHSI_ASSIGN_OR_RETURN(applied.gain, readGain(f, l, o));
  if (l.has_binning) {
    MVHSI_ASSIGN_OR_RETURN(const int64_t bin, f.getInt("BinningHorizontal"));
    applied.binning = int(bin);
  }
  MVHSI_ASSIGN_OR_RETURN(applied.roi, readRegion(f, l, applied.binning));
  MVHSI_ASSIGN_OR_RETURN(const MonoFormat format, currentMonoFormat(f));
  applied.bit_depth = significantBits(format);
  return applied;
}

StatusOr<MonoFormat> currentMonoFormat(const Features& f) {
  MVHSI_ASSIGN_OR_RETURN(const std::string name, f.getEnum("PixelFormat"));
  for (MonoFormat m : {MonoFormat::Mono8, MonoFormat::Mono12, MonoFormat::Mono12Packed, MonoFormat::Mono12p,
                       MonoFormat::Mono16})
    if (monoFormatName(m) == name) return m;
  return absl::FailedPreconditionError(
      fmt::format("PixelFormat is '{}', not a monochrome format this backend reads (Mono8, Mono12, "
                  "Mono12p, Mono12Packed, Mono16)",
                  name));
}

}  // namespace mvhsi::drivers::aravis
