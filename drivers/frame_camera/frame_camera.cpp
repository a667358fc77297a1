// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/frame_camera.h"

#include <fmt/format.h>

#include <algorithm>

namespace mvhsi::drivers {

std::string_view toString(TriggerMode mode) {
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

std::string_view toString(TriggerActivation activation) {
  switch (activation) {
    case TriggerActivation::RisingEdge:
      return "rising_edge";
    case TriggerActivation::FallingEdge:
      return "falling_edge";
    case TriggerActivation::LevelHigh:
      return "level_high";
    case TriggerActivation::LevelLow:
      return "level_low";
  }
  return "?";
}

std::string_view toString(PixelFormat format) {
  switch (format) {
    case PixelFormat::Mono8:
      return "Mono8";
    case PixelFormat::Mono12:
      return "Mono12";
    case PixelFormat::Mono16:
      return "Mono16";
  }
  return "?";
}

Status FrameCamera::waitExposureEnd(std::chrono::nanoseconds, std::stop_token) {
  return absl::UnimplementedError(
      fmt::format("{} ({}): the camera does not signal the end of an exposure", info().id, info().backend));
}

TriggerMode singleFrameTrigger(const FrameCameraCapabilities& capabilities) {
  const auto& modes = capabilities.trigger_modes;
  auto has = [&](TriggerMode m) { return std::find(modes.begin(), modes.end(), m) != modes.end(); };
  return !has(TriggerMode::Software) && has(TriggerMode::FreeRun) ? TriggerMode::FreeRun
                                                                  : TriggerMode::Software;
}

StatusOr<Frame> FrameCamera::snap(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  FrameSettings s = settings();
  const TriggerMode mode = singleFrameTrigger(capabilities());
  if (s.trigger != mode) {
    s.trigger = mode;
    MVHSI_ASSIGN_OR_RETURN(s, configure(s));
  }
  MVHSI_RETURN_IF_ERROR(startAcquisition(mode == TriggerMode::FreeRun ? 4 : 1));
  Status st = mode == TriggerMode::FreeRun ? OkStatus() : trigger();
  StatusOr<Frame> frame = st.ok() ? waitFrame(timeout, cancel) : StatusOr<Frame>(st);
  // Stop even after an error so the camera is ready for the next snap; the first error wins.
  Status stop = stopAcquisition();
  if (!frame.ok()) return frame.status();
  if (!stop.ok()) return stop;
  return frame;
}

}  // namespace mvhsi::drivers
