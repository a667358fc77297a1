// SPDX-License-Identifier: Apache-2.0
// The hardware frame-camera backends of the rig config: "aravis" (GigE Vision / USB3 Vision, when Aravis was
// found) and "v4l2". Keys are documented in docs/drivers/aravis.md and docs/drivers/v4l2.md and, one by one,
// in daemon/config/aravis-ccd.yaml and v4l2-ccd.yaml.
#include "drivers/frame_camera/frame_settings_properties.h"
#include "drivers/frame_camera/v4l2_frame_camera.h"
#include "drivers/rig/rig.h"

#if MVHSI_HAVE_ARAVIS
#include "drivers/frame_camera/aravis_frame_camera.h"
#endif

namespace mvhsi::drivers {
namespace {

// The FrameSettings keys both backends share; `modes` are the trigger modes the backend can do.
FrameSettings readInitialSettings(ParamReader& p, FrameSettings s, const std::vector<std::string>& modes) {
  s.exposure_s = p.number("exposure_s", s.exposure_s, 1e-6, 3600.0);
  s.gain = p.number("gain", s.gain, 0.0);
  s.binning = int(p.integer("binning", s.binning, 1, 8));
  if (s.binning != 1 && s.binning != 2 && s.binning != 4 && s.binning != 8)
    p.fail("binning", fmt::format("must be 1, 2, 4 or 8, got {}", s.binning));
  s.bit_depth = int(p.integer("bit_depth", s.bit_depth, 8, 16));
  if (s.bit_depth != 8 && s.bit_depth != 12 && s.bit_depth != 16)
    p.fail("bit_depth", fmt::format("must be 8, 12 or 16, got {}", s.bit_depth));
  const std::string mode = p.text("trigger", std::string(triggerModeName(s.trigger)), modes);
  s.trigger = parseTriggerMode(mode).value_or(s.trigger);
  s.roi.x = int(p.integer("roi_x", 0, 0, 65535));
  s.roi.y = int(p.integer("roi_y", 0, 0, 65535));
  s.roi.width = int(p.integer("roi_width", 0, 0, 65535));
  s.roi.height = int(p.integer("roi_height", 0, 0, 65535));
  if ((s.roi.width == 0) != (s.roi.height == 0))
    p.fail(s.roi.width == 0 ? "roi_width" : "roi_height",
           "roi_width and roi_height go together (both 0 = the full sensor)");
  if (s.roi.empty()) s.roi = cv::Rect();
  return s;
}

cv::Size readSensor(ParamReader& p) {
  return {int(p.integer("sensor_width", 0, 0, 65535)), int(p.integer("sensor_height", 0, 0, 65535))};
}

std::string requiredCamera(ParamReader& p, const std::string& example) {
  const std::string camera = p.text("camera", "");
  if (camera.empty() && p.status().ok())
    p.fail("camera", fmt::format("is required: the camera's {}", example));
  return camera;
}

StatusOr<std::unique_ptr<Device>> makeV4l2(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  V4l2FrameCameraConfig c;
  c.id = std::string(toString(role));
  c.model = p.text("model", c.model);
  c.path = requiredCamera(p, "video node (/dev/video0, or a /dev/v4l/by-id/ name that survives replugging)");
  c.path_key = p.where("camera");
  const std::string format = p.text("pixel_format", "auto", {"auto", "Y16", "Y12", "GREY", "YUYV"});
  c.fourcc = format == "Y16"    ? V4L2_PIX_FMT_Y16
             : format == "Y12"  ? V4L2_PIX_FMT_Y12
             : format == "GREY" ? V4L2_PIX_FMT_GREY
             : format == "YUYV" ? V4L2_PIX_FMT_YUYV
                                : 0;
  c.gain_raw_per_unit = p.number("gain_raw_per_unit", c.gain_raw_per_unit, 1e-6);
  c.buffer_count = int(p.integer("buffer_count", c.buffer_count, 1, 64));
  c.sensor = readSensor(p);
  c.initial = readInitialSettings(p, c.initial, {"free_run"});
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<V4l2FrameCamera>(std::move(c), ctx.clock));
}

#if MVHSI_HAVE_ARAVIS
StatusOr<std::unique_ptr<Device>> makeAravis(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  AravisFrameCameraConfig c;
  c.id = std::string(toString(role));
  c.model = p.text("model", c.model);
  c.connect.camera = requiredCamera(p, "Aravis id, serial number or IP address (`arv-tool-0.8` lists them)");
  c.camera_key = p.where("camera");
  c.connect.enable_fake_interface = p.flag("fake_interface", false);
  aravis::SettingsOptions& s = c.settings;
  s.gain_scale = p.text("gain_scale", "db", {"db", "linear"}) == "linear" ? aravis::GainScale::Linear
                                                                          : aravis::GainScale::Decibel;
  s.gain_raw_per_unit = p.number("gain_raw_per_unit", s.gain_raw_per_unit, 1e-6);
  s.trigger_line = p.text("trigger_line", s.trigger_line);
  s.frame_rate_hz = p.number("frame_rate_hz", s.frame_rate_hz, 0.0, 100000.0);
  aravis::StreamOptions& o = c.stream;
  const std::string socket = p.text("packet_socket", "auto", {"auto", "on", "off"});
  o.packet_socket = socket == "on"    ? aravis::PacketSocket::On
                    : socket == "off" ? aravis::PacketSocket::Off
                                      : aravis::PacketSocket::Auto;
  o.packet_resend = p.flag("packet_resend", o.packet_resend);
  o.packet_timeout_us = int(p.integer("packet_timeout_us", o.packet_timeout_us, 0, 10'000'000));
  o.frame_retention_us = int(p.integer("frame_retention_us", o.frame_retention_us, 0, 60'000'000));
  o.buffer_count = int(p.integer("buffer_count", o.buffer_count, 1, 256));
  o.packet_size = int(p.integer("packet_size", o.packet_size, 0, 65535));  // 0 = negotiate
  c.close_timeout =
      std::chrono::milliseconds(p.integer("close_timeout_ms", c.close_timeout.count(), 0, 60000));
  c.sensor = readSensor(p);
  c.initial = readInitialSettings(p, c.initial, {"software", "hardware", "free_run"});
  c.initial.trigger_line = s.trigger_line;
  const std::string activation =
      p.text("trigger_activation", "RisingEdge", {"RisingEdge", "FallingEdge", "LevelHigh", "LevelLow"});
  c.initial.trigger_activation =
      aravis::parseGenicamActivation(activation).value_or(TriggerActivation::RisingEdge);
  c.initial.trigger_delay_s = p.number("trigger_delay_s", 0.0, 0.0, 10.0);
  c.features_key = p.where("features");
  const YAML::Node features = p.raw("features");
  if (features && !features.IsNull()) {
    if (!features.IsMap()) {
      p.fail("features", "must map GenICam feature names to values ({GevSCPD: 1000, …})");
    } else {
      for (const auto& kv : features) {  // in file order: UserSetSelector before UserSetLoad
        if (!kv.second.IsScalar()) {
          p.fail("features", fmt::format("'{}' needs a scalar value", kv.first.Scalar()));
          break;
        }
        c.features.emplace_back(kv.first.Scalar(), kv.second.Scalar());
      }
    }
  }
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<AravisFrameCamera>(std::move(c), ctx.clock));
}
#endif

}  // namespace

void registerFrameCameraBackends(BackendRegistry& registry) {
  registry.add(DeviceKind::FrameCamera, "v4l2", makeV4l2, false);
#if MVHSI_HAVE_ARAVIS
  registry.add(DeviceKind::FrameCamera, "aravis", makeAravis, false);
#endif
}

}  // namespace mvhsi::drivers
