// SPDX-License-Identifier: Apache-2.0
// The "sim" backend of every device kind: reads its parameters from the rig config (docs/drivers.md lists
// them) and builds the simulated device on the rig's SimWorld.
#include "drivers/frame_camera/sim_frame_camera.h"
#include "drivers/light_source/sim_lamp.h"
#include "drivers/light_source/sim_light_source.h"
#include "drivers/rig/rig.h"
#include "drivers/still_camera/sim_still_camera.h"
#include "drivers/trigger/sim_trigger.h"
#include "drivers/tunable_filter/sim_tunable_filter.h"

namespace mvhsi::drivers {
namespace {

// The keys every simulated device has: model and serial (defaults: the config's own), zero_latency
// (default: the rig's) and the fault to arm. The role is the device's id.
void readCommon(simulation::SimDeviceConfig& c, DeviceRole role, ParamReader& p, const BackendContext& ctx,
                bool frames) {
  c.id = std::string(toString(role));
  c.model = p.text("model", c.model);
  c.serial = p.text("serial", c.serial);
  c.zero_latency = p.flag("zero_latency", ctx.zero_latency);
  std::vector<std::string> kinds = {"none", "timeout", "disconnect"};
  if (frames) kinds.push_back("bad_frame");
  c.faults.fault =
      simulation::parseFault(p.text("sim_fault", "none", kinds)).value_or(simulation::Fault::None);
  c.faults.after = p.integer("sim_fault_after", 0, 0);
  c.faults.repeat = p.flag("sim_fault_repeat", false);
}

// width and height (each from `min_side` to 16384 px) and bit_depth (`low` or `high`) of a camera.
void readImageFormat(ParamReader& p, cv::Size& size, int min_side, int& bit_depth, int low, int high) {
  size.width = int(p.integer("width", size.width, min_side, 16384));
  size.height = int(p.integer("height", size.height, min_side, 16384));
  bit_depth = int(p.integer("bit_depth", bit_depth, low, high));
  if (bit_depth != low && bit_depth != high)
    p.fail("bit_depth", fmt::format("must be {} or {}, got {}", low, high, bit_depth));
}

// min_nm and max_nm of a filter's or a light source's range.
void readWavelengthRange(ParamReader& p, double& min_nm, double& max_nm) {
  min_nm = p.number("min_nm", min_nm, 200.0, 2500.0);
  max_nm = p.number("max_nm", max_nm, 200.0, 2500.0);
  if (max_nm <= min_nm) p.fail("max_nm", fmt::format("must exceed min_nm ({}), got {}", min_nm, max_nm));
}

Status needWorld(const BackendContext& ctx) {
  if (!ctx.world) return absl::InternalError("simulated backend without a SimWorld");
  return OkStatus();
}

// The device, once every parameter read well.
template <class SimBackend, class Config>
StatusOr<std::unique_ptr<Device>> build(const Config& c, const ParamReader& p, const BackendContext& ctx) {
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<SimBackend>(c, *ctx.world, ctx.clock));
}

StatusOr<std::unique_ptr<Device>> makeDslr(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  MVHSI_RETURN_IF_ERROR(needWorld(ctx));
  SimStillCameraConfig c;
  readCommon(c, role, p, ctx, /*frames=*/true);
  readImageFormat(p, c.image_size, 64, c.bit_depth, 8, 16);
  c.shutter_lag_ms = p.number("shutter_lag_ms", c.shutter_lag_ms, 0.0);
  c.transfer_ms = p.number("transfer_ms", c.transfer_ms, 0.0);
  c.live_view_ms = p.number("live_view_ms", c.live_view_ms, 0.0);
  c.timeout_ms = p.number("timeout_ms", c.timeout_ms, 0.0);
  c.initial.iso = int(p.integer("iso", c.initial.iso, SimStillCamera::kMinIso, SimStillCamera::kMaxIso));
  c.initial.shutter_s =
      p.number("shutter_s", c.initial.shutter_s, SimStillCamera::kMinShutterS, SimStillCamera::kMaxShutterS);
  c.initial.aperture_f = p.number("aperture_f", c.initial.aperture_f, SimStillCamera::kMinAperture,
                                  SimStillCamera::kMaxAperture);
  c.initial.raw = p.flag("raw", false);
  return build<SimStillCamera>(c, p, ctx);
}

StatusOr<std::unique_ptr<Device>> makeCcd(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  MVHSI_RETURN_IF_ERROR(needWorld(ctx));
  SimFrameCameraConfig c;
  readCommon(c, role, p, ctx, /*frames=*/true);
  readImageFormat(p, c.sensor, 16, c.native_bit_depth, 12, 16);
  c.min_exposure_s = p.number("min_exposure_s", c.min_exposure_s, 1e-6);
  c.max_exposure_s = p.number("max_exposure_s", c.max_exposure_s, 1e-6);
  if (c.max_exposure_s < c.min_exposure_s)
    p.fail("max_exposure_s",
           fmt::format("must be ≥ min_exposure_s ({}), got {}", c.min_exposure_s, c.max_exposure_s));
  c.max_gain = p.number("max_gain", c.max_gain, 1.0);
  c.readout_ms = p.number("readout_ms", c.readout_ms, 0.0);
  c.sensor_temperature_c = p.number("sensor_temperature_c", c.sensor_temperature_c, -100.0, 60.0);
  c.trigger_input_line = p.text("trigger_input_line", c.trigger_input_line);
  c.exposure_output_line = p.text("exposure_output_line", c.exposure_output_line);
  c.initial.exposure_s = p.number("exposure_s", c.initial.exposure_s, c.min_exposure_s, c.max_exposure_s);
  c.initial.gain = p.number("gain", c.initial.gain, 1.0, c.max_gain);
  c.initial.binning = int(p.integer("binning", 1, 1, 8));
  c.initial.bit_depth = c.native_bit_depth;
  return build<SimFrameCamera>(c, p, ctx);
}

StatusOr<std::unique_ptr<Device>> makeLctf(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  MVHSI_RETURN_IF_ERROR(needWorld(ctx));
  SimTunableFilterConfig c;
  readCommon(c, role, p, ctx, /*frames=*/false);
  readWavelengthRange(p, c.range.min_nm, c.range.max_nm);
  c.range.fwhm_nm = p.number("fwhm_nm", c.range.fwhm_nm, 0.1, 100.0);
  c.peak_transmission = p.number("peak_transmission", c.peak_transmission, 0.01, 1.0);
  c.settle_ms = p.number("settle_ms", c.settle_ms, 0.0, 10000.0);
  c.command_ms = p.number("command_ms", c.command_ms, 0.0, 10000.0);
  c.answer_timeout_ms = p.number("answer_timeout_ms", c.answer_timeout_ms, 0.0, 60000.0);
  c.initial_nm = p.number("initial_nm", c.initial_nm, c.range.min_nm, c.range.max_nm);
  return build<SimTunableFilter>(c, p, ctx);
}

StatusOr<std::unique_ptr<Device>> makeLight(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  MVHSI_RETURN_IF_ERROR(needWorld(ctx));
  const std::string type =
      p.text("type", role == DeviceRole::Lamp ? "broadband" : "tunable", {"tunable", "broadband"});
  if (role == DeviceRole::Ol490 && type != "tunable")
    p.fail("type",
           "must be 'tunable': the ol490 role selects bands (use the lamp role for a broadband lamp)");
  if (type == "broadband") {
    SimLampConfig c;
    readCommon(c, role, p, ctx, /*frames=*/false);
    c.colour_temperature_k = p.number("colour_temperature_k", c.colour_temperature_k, 1000.0, 10000.0);
    c.switching_ms = p.number("switching_ms", c.switching_ms, 0.0, 60000.0);
    return build<SimLamp>(c, p, ctx);
  }
  SimLightSourceConfig c;
  readCommon(c, role, p, ctx, /*frames=*/false);
  readWavelengthRange(p, c.range.min_nm, c.range.max_nm);
  c.range.resolution_nm = p.number("resolution_nm", c.range.resolution_nm, 0.1, 100.0);
  c.switching_ms = p.number("switching_ms", c.switching_ms, 0.0, 60000.0);
  c.command_ms = p.number("command_ms", c.command_ms, 0.0, 10000.0);
  c.answer_timeout_ms = p.number("answer_timeout_ms", c.answer_timeout_ms, 0.0, 60000.0);
  return build<SimLightSource>(c, p, ctx);
}

StatusOr<std::unique_ptr<Device>> makeTrigger(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  MVHSI_RETURN_IF_ERROR(needWorld(ctx));
  SimTriggerConfig c;
  readCommon(c, role, p, ctx, /*frames=*/false);
  if (p.has("lines")) {
    const YAML::Node lines = p.raw("lines");
    if (!lines.IsSequence() || lines.size() == 0) {
      p.fail("lines", "must be a non-empty list of {name, direction: output|input, active_low}");
    } else {
      c.lines.clear();
      for (size_t i = 0; i < lines.size(); ++i) {
        ParamReader l(lines[i], p.file(), fmt::format("devices.{}.lines[{}]", toString(role), i));
        TriggerLine line;
        line.name = l.text("name", "");
        if (line.name.empty()) l.fail("name", "is required");
        line.direction = l.text("direction", "output", {"output", "input"}) == "input"
                             ? LineDirection::Input
                             : LineDirection::Output;
        line.active_low = l.flag("active_low", false);
        for (const auto& other : c.lines)
          if (other.name == line.name) l.fail("name", fmt::format("'{}' is listed twice", line.name));
        Status st = l.finish();
        if (!st.ok()) return st;
        c.lines.push_back(line);
      }
    }
  }
  return build<SimTrigger>(c, p, ctx);
}

}  // namespace

void registerSimBackends(BackendRegistry& registry) {
  registry.add(DeviceKind::StillCamera, "sim", makeDslr, true);
  registry.add(DeviceKind::FrameCamera, "sim", makeCcd, true);
  registry.add(DeviceKind::TunableFilter, "sim", makeLctf, true);
  registry.add(DeviceKind::LightSource, "sim", makeLight, true);
  registry.add(DeviceKind::Trigger, "sim", makeTrigger, true);
}

}  // namespace mvhsi::drivers
