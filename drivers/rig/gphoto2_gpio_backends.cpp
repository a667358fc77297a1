// SPDX-License-Identifier: Apache-2.0
// The rig-config factories of the gphoto2 still camera, the gpiod trigger and the gpio / manual lamps
// (docs/drivers/gphoto2.md, gpiod.md, lamps.md list their keys). Each backend registers only when its
// library is built (MVHSI_HAVE_GPHOTO2, MVHSI_HAVE_GPIOD); the manual lamp needs none.
#include <fmt/format.h>

#include "drivers/light_source/gpio_lamp.h"
#include "drivers/light_source/manual_lamp.h"
#include "drivers/rig/rig.h"
#include "drivers/still_camera/gphoto2_still_camera.h"
#include "drivers/trigger/gpiod_trigger.h"
#if MVHSI_HAVE_GPHOTO2
#include "drivers/transport/gphoto2_camera_lib.h"
#endif
#if MVHSI_HAVE_GPIOD
#include "drivers/transport/gpio_chip_gpiod.h"
#endif
#if MVHSI_HAVE_LIBUSB
#include "drivers/transport/usb_device_libusb.h"
#endif

namespace mvhsi::drivers {
namespace {

// Remembers where each key was read, for errors the device finds only at open().
struct Where {
  ParamReader& p;
  std::map<std::string, std::string>& where;
  std::string text(const std::string& key, const std::string& fallback,
                   const std::vector<std::string>& allowed = {}) {
    where[key] = p.where(key);
    return p.text(key, fallback, allowed);
  }
  void mark(const std::string& key) { where[key] = p.where(key); }
};

Status notForOl490(DeviceRole role, ParamReader& p, const char* backend) {
  if (role != DeviceRole::Ol490) return OkStatus();
  p.fail("backend",
         fmt::format("'{}' is a broadband lamp: the ol490 role needs a tunable source (sim)", backend));
  return p.status();
}

GpioDrive readDrive(ParamReader& p) {
  const std::string d = p.text("drive", "push-pull", {"push-pull", "open-drain", "open-source"});
  return d == "open-drain"    ? GpioDrive::OpenDrain
         : d == "open-source" ? GpioDrive::OpenSource
                              : GpioDrive::PushPull;
}

// `offset` or `line` (the kernel's name), exactly one.
void readLineRef(ParamReader& p, std::optional<unsigned>& offset, std::string& name) {
  if (p.has("offset")) offset = unsigned(p.integer("offset", 0, 0, 1023));
  name = p.text("line", "");
  if (offset.has_value() == !name.empty())
    p.fail(offset ? "line" : "offset",
           "give the line by its offset on the chip or by its kernel name (line: GPIO17), "
           "exactly one of them (gpioinfo lists both)");
}

std::shared_ptr<UsbBus> systemUsb() {
#if MVHSI_HAVE_LIBUSB
  auto bus = LibusbBus::create();
  if (bus.ok()) return std::shared_ptr<UsbBus>(std::move(*bus));
#endif
  return nullptr;  // only the "no camera" message loses its list of USB devices
}

StatusOr<std::unique_ptr<Device>> makeGphoto2(DeviceRole role, ParamReader& p, const BackendContext& ctx,
                                              std::shared_ptr<Gphoto2Library> library) {
  Gphoto2StillCameraConfig c;
  c.id = std::string(toString(role));
  Where w{p, c.where};
  c.connection.model = w.text("camera", "");
  c.connection.port = w.text("port", "");
  const std::string mode = w.text("capture_mode", "capture", {"capture", "trigger", "external"});
  c.mode = mode == "trigger"    ? Gphoto2CaptureMode::Trigger
           : mode == "external" ? Gphoto2CaptureMode::External
                                : Gphoto2CaptureMode::Capture;
  c.folder = w.text("folder", c.folder);
  c.iso_widget = w.text("iso_widget", c.iso_widget);
  c.shutter_widget = w.text("shutter_widget", c.shutter_widget);
  c.aperture_widget = w.text("aperture_widget", c.aperture_widget);
  c.format_widget = w.text("format_widget", c.format_widget);
  c.format_jpeg = w.text("format_jpeg", c.format_jpeg);
  c.format_raw = w.text("format_raw", c.format_raw);
  w.mark("delete_from_card");
  c.delete_from_card = p.flag("delete_from_card", false);
  c.capture_timeout_ms = p.number("capture_timeout_ms", c.capture_timeout_ms, 100.0, 600000.0);
  c.event_drain_ms = p.number("event_drain_ms", c.event_drain_ms, 0.0, 60000.0);
  c.poll_ms = p.number("poll_ms", c.poll_ms, 10.0, 10000.0);
  c.image_size.width = int(p.integer("width", c.image_size.width, 16, 65536));
  c.image_size.height = int(p.integer("height", c.image_size.height, 16, 65536));
  for (const char* key : {"iso", "shutter_s", "aperture_f"}) w.mark(key);
  c.initial.iso = int(p.integer("iso", c.initial.iso, 25, 409600));
  c.initial.shutter_s = p.number("shutter_s", c.initial.shutter_s, 1e-5, 3600.0);
  c.initial.aperture_f = p.number("aperture_f", c.initial.aperture_f, 0.5, 128.0);
  c.initial.raw = p.flag("raw", false);
  if (!c.connection.port.empty() && c.connection.model.empty() && c.connection.port.rfind("usb:", 0) != 0)
    p.fail("camera",
           fmt::format("is needed with port '{}': autodetect probes only USB (camera: \"Directory Browse\" "
                       "for disk:, \"Pentax K20D\" for the pentax camlib's usbscsi:)",
                       c.connection.port));
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(
      std::make_unique<Gphoto2StillCamera>(c, std::move(library), systemUsb(), ctx.clock));
}

StatusOr<std::unique_ptr<Device>> makeGpiodTrigger(DeviceRole role, ParamReader& p, const BackendContext& ctx,
                                                   std::shared_ptr<GpioChips> chips) {
  GpiodTriggerConfig c;
  c.id = std::string(toString(role));
  Where w{p, c.where};
  c.chip = w.text("chip", c.chip);
  c.consumer = p.text("consumer", c.consumer);
  const YAML::Node lines = p.raw("lines");
  if (!lines || !lines.IsSequence() || lines.size() == 0) {
    p.fail("lines", "must list the lines: [{name, direction: output|input, offset: N or line: NAME, …}]");
    return p.status();
  }
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string key = fmt::format("lines[{}]", i);
    ParamReader l(lines[i], p.file(), fmt::format("devices.{}.{}", toString(role), key));
    c.where[key] = l.where("name");
    GpiodLineConfig line;
    line.line.name = l.text("name", "");
    if (line.line.name.empty())
      l.fail("name", "is required (the role of the line: dslr_shutter, ccd_trigger, …)");
    const bool input = l.text("direction", "output", {"output", "input"}) == "input";
    line.line.direction = input ? LineDirection::Input : LineDirection::Output;
    line.line.active_low = l.flag("active_low", false);
    readLineRef(l, line.offset, line.kernel_name);
    const std::string bias = l.text("bias", "as-is", {"as-is", "disabled", "pull-up", "pull-down"});
    line.bias = bias == "disabled"    ? GpioBias::Disabled
                : bias == "pull-up"   ? GpioBias::PullUp
                : bias == "pull-down" ? GpioBias::PullDown
                                      : GpioBias::AsIs;
    line.drive = readDrive(l);
    const std::string edges = l.text("edges", "rising", {"rising", "falling", "both"});
    line.edges = edges == "both"      ? GpioEdges::Both
                 : edges == "falling" ? GpioEdges::Falling
                                      : GpioEdges::Rising;
    for (const auto& other : c.lines)
      if (other.line.name == line.line.name)
        l.fail("name", fmt::format("'{}' is listed twice", line.line.name));
    MVHSI_RETURN_IF_ERROR(l.finish());
    c.lines.push_back(line);
  }
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<GpiodTrigger>(c, std::move(chips), ctx.clock));
}

StatusOr<std::unique_ptr<Device>> makeGpioLamp(DeviceRole role, ParamReader& p, const BackendContext& ctx,
                                               std::shared_ptr<GpioChips> chips) {
  MVHSI_RETURN_IF_ERROR(notForOl490(role, p, "gpio"));
  GpioLampConfig c;
  c.id = std::string(toString(role));
  Where w{p, c.where};
  c.chip = w.text("chip", c.chip);
  w.mark("line");
  readLineRef(p, c.offset, c.line_name);
  c.active_low = p.flag("active_low", false);
  c.drive = readDrive(p);
  c.consumer = p.text("consumer", c.consumer);
  c.model = p.text("model", c.model);
  c.warmup_ms = p.number("warmup_ms", c.warmup_ms, 0.0, 600000.0);
  c.cooldown_ms = p.number("cooldown_ms", c.cooldown_ms, 0.0, 600000.0);
  c.colour_temperature_k = p.number("colour_temperature_k", c.colour_temperature_k, 1000.0, 10000.0);
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<GpioLamp>(c, std::move(chips), ctx.clock));
}

StatusOr<std::unique_ptr<Device>> makeManualLamp(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  MVHSI_RETURN_IF_ERROR(notForOl490(role, p, "manual"));
  ManualLampConfig c;
  c.id = std::string(toString(role));
  c.model = p.text("model", c.model);
  c.name = p.text("name", c.name);
  c.warmup_ms = p.number("warmup_ms", c.warmup_ms, 0.0, 600000.0);
  if (p.has("operator_timeout_s")) c.operator_timeout_s = p.number("operator_timeout_s", 0.0, 1.0, 86400.0);
  c.colour_temperature_k = p.number("colour_temperature_k", c.colour_temperature_k, 1000.0, 10000.0);
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<ManualLamp>(c, ctx.operator_prompter, ctx.clock));
}

}  // namespace

void registerGphoto2GpioBackendsOn(BackendRegistry& registry, std::shared_ptr<Gphoto2Library> gphoto2,
                                   std::shared_ptr<GpioChips> chips) {
  if (gphoto2)
    registry.add(
        DeviceKind::StillCamera, "gphoto2",
        [gphoto2](DeviceRole role, ParamReader& p, const BackendContext& ctx) {
          return makeGphoto2(role, p, ctx, gphoto2);
        },
        false);
  if (chips) {
    registry.add(
        DeviceKind::Trigger, "gpiod",
        [chips](DeviceRole role, ParamReader& p, const BackendContext& ctx) {
          return makeGpiodTrigger(role, p, ctx, chips);
        },
        false);
    registry.add(
        DeviceKind::LightSource, "gpio",
        [chips](DeviceRole role, ParamReader& p, const BackendContext& ctx) {
          return makeGpioLamp(role, p, ctx, chips);
        },
        false);
  }
  registry.add(DeviceKind::LightSource, "manual", makeManualLamp, false);
}

void registerGphoto2GpioBackends(BackendRegistry& registry) {
  std::shared_ptr<Gphoto2Library> gphoto2;
  std::shared_ptr<GpioChips> chips;
#if MVHSI_HAVE_GPHOTO2
  gphoto2 = std::make_shared<LibGphoto2>();
#endif
#if MVHSI_HAVE_GPIOD
  chips = std::make_shared<GpiodChips>();
#endif
  registerGphoto2GpioBackendsOn(registry, std::move(gphoto2), std::move(chips));
}

}  // namespace mvhsi::drivers
