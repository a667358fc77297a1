// SPDX-License-Identifier: Apache-2.0
// FrameSettings ↔ GenICam features (SFNC names, with the pre-SFNC ones Aravis also knows: ExposureTimeAbs,
// GainRaw). Register state outlives a connection, so reset() puts every feature this backend relies on into
// a known state before anything else: a TriggerMode left On by the last client would starve this one.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "drivers/frame_camera/aravis_features.h"
#include "drivers/frame_camera/frame_camera.h"
#include "drivers/frame_camera/mono_pixels.h"

namespace mvhsi::drivers::aravis {

// How FrameSettings::gain (linear, 1 = unity) maps to the camera's gain feature.
enum class GainScale {
  Decibel,  // "Gain" in dB (SFNC): dB = 20·log10(gain)
  Linear,   // "Gain" as a factor
  Raw,      // "GainRaw" counts: raw = min + (gain - 1) · raw_per_unit (vendor specific; check on the bench)
};

struct SettingsOptions {
  GainScale gain_scale = GainScale::Decibel;  // used when the camera has "Gain"
  double gain_raw_per_unit = 1.0;             // used when it has only "GainRaw"
  // TriggerSource for TriggerMode::Hardware when FrameSettings::trigger_line is empty.
  std::string trigger_line = "Line0";
  double frame_rate_hz = 0;  // AcquisitionFrameRate for free-run; 0 leaves the camera's
};

// What the camera allows, read once at open (getters never touch the camera).
struct CameraLimits {
  cv::Size sensor;  // unbinned pixels
  double min_exposure_s = 0, max_exposure_s = 0;
  double min_gain = 1, max_gain = 1;  // linear
  int max_binning = 1;
  bool has_binning = false;
  std::vector<int> bit_depths;                         // 8, 12, 16 among the PixelFormat entries
  std::vector<std::string> trigger_sources;            // TriggerSource entries ("Software", "Line0", …)
  std::vector<TriggerActivation> trigger_activations;  // the TriggerActivation entries this backend names
  bool software_trigger = false;
  std::string trigger_delay_feature;  // "TriggerDelay", "TriggerDelayAbs" or "" (none)
  double max_trigger_delay_s = 0;
  std::string exposure_feature;  // "ExposureTime" or "ExposureTimeAbs"
  std::string gain_feature;      // "Gain", "GainRaw" or "" (no gain control)
  int64_t gain_raw_min = 0;
  std::vector<std::string> pixel_formats;  // every PixelFormat entry, for messages
};

// Stops a running acquisition, turns every trigger off, Continuous acquisition, auto exposure and auto gain
// off: the state every later call assumes.
Status resetCamera(Features& features);

StatusOr<CameraLimits> readLimits(const Features& features, const SettingsOptions& options);

// What FrameCamera::capabilities() reports for a camera with these limits.
FrameCameraCapabilities capabilitiesOf(const CameraLimits& limits);

// The GenICam TriggerActivation entry ("RisingEdge", …) and back.
std::string_view genicamName(TriggerActivation activation);
std::optional<TriggerActivation> parseGenicamActivation(std::string_view name);

// Checks `wanted` against the limits (InvalidArgument / OutOfRange naming the setting), writes it and reads
// back what the camera applied (exposure and ROI snap to the camera's steps).
StatusOr<FrameSettings> applySettings(Features& features, const CameraLimits& limits,
                                      const SettingsOptions& options, const FrameSettings& wanted);

// The PixelFormat now selected, as a MonoFormat (FailedPrecondition for a colour or unknown format).
StatusOr<MonoFormat> currentMonoFormat(const Features& features);

}  // namespace mvhsi::drivers::aravis
