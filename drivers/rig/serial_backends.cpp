// SPDX-License-Identifier: Apache-2.0
// The serial backends of the rig config: varispec and kurios (TunableFilter), cornerstone (the tunable
// LightSource), and ol490, which is refused with the reason. Their keys are in docs/drivers/<backend>.md.
// No device is opened here: a port that does not exist or a device that does not answer is reported by
// open(), naming the config file, line and key (`port`) taken from here.
#include "drivers/light_source/cornerstone_light_source.h"
#include "drivers/rig/rig.h"
#include "drivers/tunable_filter/kurios_tunable_filter.h"
#include "drivers/tunable_filter/varispec_tunable_filter.h"

namespace mvhsi::drivers {
namespace {

Clock::Duration ms(double v) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double, std::milli>(v));
}

transport::SerialEndpoint readEndpoint(ParamReader& p, int default_baud, bool baud_is_fixed) {
  transport::SerialEndpoint e;
  e.port = p.text("port", "");
  e.port_where = p.where("port");
  if (e.port.empty())
    p.fail(
        "port",
        "is required: the serial device, e.g. /dev/serial/by-id/usb-FTDI_…-port0 (`ls /dev/serial/by-id/`)");
  e.settings.baud = default_baud;
  if (!baud_is_fixed) {
    e.settings.baud = int(p.integer("baud", default_baud));
    if (!transport::supportedBaud(e.settings.baud))
      p.fail("baud", fmt::format("must be 9600, 19200, 38400, 57600 or 115200, got {}", e.settings.baud));
  }
  return e;
}

double required(ParamReader& p, const std::string& key, double min, double max, const std::string& why) {
  if (!p.has(key)) p.fail(key, "is required: " + why);
  return p.number(key, 0.0, min, max);
}

void readRange(ParamReader& p, double& lo, double& hi) {
  lo = p.number("min_nm", lo, 200.0, 2500.0);
  hi = p.number("max_nm", hi, 200.0, 2500.0);
  if (hi <= lo) p.fail("max_nm", fmt::format("must exceed min_nm ({}), got {}", lo, hi));
}

StatusOr<std::unique_ptr<Device>> makeVarispec(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  VarispecConfig c;
  c.id = std::string(toString(role));
  c.endpoint = readEndpoint(p, 9600, false);
  if (c.endpoint.settings.baud != 9600 && c.endpoint.settings.baud != 115200)
    p.fail("baud", fmt::format("must be 9600 (the default) or 115200 (switched on the controller), got {}",
                               c.endpoint.settings.baud));
  c.model = p.text("model", c.model);
  readRange(p, c.range.min_nm, c.range.max_nm);
  c.range.fwhm_nm = p.number("fwhm_nm", c.range.fwhm_nm, 0.1, 100.0);
  c.peak_transmission = p.number("peak_transmission", c.peak_transmission, 0.01, 1.0);
  c.settle_ms = p.number("settle_ms", c.settle_ms, 0.0, 10000.0);
  c.timing.answer_timeout = ms(p.number("answer_timeout_ms", 600.0, 10.0, 60000.0));
  c.timing.init_timeout = ms(1000.0 * p.number("init_timeout_s", 120.0, 1.0, 3600.0));
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<VarispecTunableFilter>(c, ctx.clock));
}

StatusOr<std::unique_ptr<Device>> makeKurios(DeviceRole role, ParamReader& p, const BackendContext& ctx) {
  KuriosConfig c;
  c.id = std::string(toString(role));
  c.endpoint = readEndpoint(p, 115200, true);  // the manual's only rate
  c.model = p.text("model", c.model);
  readRange(p, c.range.min_nm, c.range.max_nm);
  const std::string bw = p.text("bandwidth", "wide", {"wide", "medium", "narrow"});
  c.bandwidth = bw == "narrow"   ? KuriosBandwidth::Narrow
                : bw == "medium" ? KuriosBandwidth::Medium
                                 : KuriosBandwidth::Wide;
  c.range.fwhm_nm = required(p, "fwhm_nm", 0.1, 200.0,
                             "the passband FWHM of the head in the chosen bandwidth mode (its data sheet)");
  c.peak_transmission = p.number("peak_transmission", c.peak_transmission, 0.01, 1.0);
  c.settle_ms = p.number("settle_ms", c.settle_ms, 0.0, 10000.0);
  c.sequence_step_ms = int(p.integer("sequence_step_ms", c.sequence_step_ms, 1, 60000));
  c.timing.answer_timeout = ms(p.number("answer_timeout_ms", 1000.0, 10.0, 60000.0));
  c.timing.ready_timeout = ms(1000.0 * p.number("ready_timeout_s", 300.0, 1.0, 3600.0));
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<KuriosTunableFilter>(c, ctx.clock));
}

StatusOr<std::unique_ptr<Device>> makeCornerstone(DeviceRole role, ParamReader& p,
                                                  const BackendContext& ctx) {
  if (role != DeviceRole::Ol490)
    p.fail("backend",
           "cornerstone is a tunable source: configure it under the ol490 role (the lamp role is the "
           "broadband lamp of LCTF mode)");
  CornerstoneConfig c;
  c.id = std::string(toString(role));
  c.endpoint = readEndpoint(p, 9600, false);
  c.crlf = p.text("line_end", "lf", {"lf", "crlf"}) == "crlf";
  c.model = p.text("model", c.model);
  readRange(p, c.range.min_nm, c.range.max_nm);
  c.range.resolution_nm = required(p, "bandwidth_nm", 0.1, 100.0,
                                   "the band FWHM the slits give (slit width × the grating's dispersion)");
  c.grating = int(p.integer("grating", 0, 0, 9));
  c.shutter_ms = p.number("shutter_ms", c.shutter_ms, 0.0, 10000.0);
  c.move_settle_ms = p.number("move_settle_ms", c.move_settle_ms, 0.0, 10000.0);
  c.typical_move_ms = p.number("typical_move_ms", c.typical_move_ms, 0.0, 600000.0);
  c.zero_order_white = p.flag("zero_order_white", false);
  c.timing.answer_timeout = ms(p.number("answer_timeout_ms", 1000.0, 10.0, 60000.0));
  c.timing.move_timeout = ms(1000.0 * p.number("move_timeout_s", 120.0, 1.0, 3600.0));
  MVHSI_RETURN_IF_ERROR(p.status());
  return std::unique_ptr<Device>(std::make_unique<CornerstoneLightSource>(c, ctx.clock));
}

// There is no public OL490 wire protocol to implement (only the vendor's Windows .NET SDK), so none is
// guessed: the config is refused with the alternatives (docs/drivers/ol490.md).
StatusOr<std::unique_ptr<Device>> refuseOl490(DeviceRole, ParamReader& p, const BackendContext&) {
  p.fail(
      "backend",
      "'ol490' cannot be driven by mvhsid: the OL490 has no public wire protocol (only Gooch & Housego's "
      "Windows .NET SDK, OL490_SDK_Dll). Use backend: sim (the simulated OL490) or backend: cornerstone (a "
      "Newport/Oriel Cornerstone monochromator with its lamp); docs/drivers/ol490.md describes how a "
      "bridge on the vendor's platform could join");
  return p.status();
}

}  // namespace

void registerSerialBackends(BackendRegistry& registry) {
  registry.add(DeviceKind::TunableFilter, "varispec", makeVarispec, false);
  registry.add(DeviceKind::TunableFilter, "kurios", makeKurios, false);
  registry.add(DeviceKind::LightSource, "cornerstone", makeCornerstone, false);
  registry.add(DeviceKind::LightSource, "ol490", refuseOl490, false);
}

}  // namespace mvhsi::drivers
