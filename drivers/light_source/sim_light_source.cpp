// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/sim_light_source.h"

#include <array>
#include <cmath>

namespace mvhsi::drivers {

using simulation::Fault;
using Code = absl::StatusCode;

Spectrum gaussianBand(double centre_nm, double fwhm_nm, double peak, double lo_nm, double hi_nm) {
  Spectrum s;
  s.step_nm = 0.5;
  s.start_nm = std::max(lo_nm, std::floor((centre_nm - 3 * fwhm_nm) * 2) / 2);
  const double end = std::min(hi_nm, centre_nm + 3 * fwhm_nm);
  const Passband shape{.centre_nm = centre_nm, .fwhm_nm = fwhm_nm, .peak_transmission = peak};
  for (double nm = s.start_nm; nm <= end + 1e-9; nm += s.step_nm) s.values.push_back(shape.transmission(nm));
  return s;
}

SimLightSource::SimLightSource(SimLightSourceConfig config, simulation::SimWorld& world, Clock& clock)
    : SimLight(config, world, clock, config.switching_ms, "light output (shutter) open", "switching"),
      config_(std::move(config)) {
  bandwidth_nm_ = std::max(config_.range.resolution_nm, 10.0);
  spectrum_ = gaussianBand(centre_nm_, bandwidth_nm_, 1.0, config_.range.min_nm, config_.range.max_nm);
  registerProperties();
}

Status SimLightSource::doOpen(std::stop_token) {
  std::lock_guard lock(mutex_);
  on_ = false;  // the shutter is closed after power-up
  settled_at_ = clock_.now();
  publish();
  return OkStatus();
}

Status SimLightSource::command(std::string_view what) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  switch (nextFault()) {
    case Fault::Disconnect:
      return disconnect(fmt::format("USB connection lost during {} (simulated disconnect)", what));
    case Fault::Timeout:
      spendMs(config_.answer_timeout_ms);
      return errorf(Code::kDeadlineExceeded, "{} not acknowledged within {:.0f} ms (simulated)", what,
                    config_.answer_timeout_ms);
    default:
      break;
  }
  spendMs(config_.command_ms);
  return OkStatus();
}

Status SimLightSource::setBand(double centre_nm, double bandwidth_nm, double intensity) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const LightSourceRange& r = config_.range;
  if (!(centre_nm >= r.min_nm && centre_nm <= r.max_nm))
    return errorf(Code::kOutOfRange, "band centre {} nm outside [{}, {}] nm", centre_nm, r.min_nm, r.max_nm);
  if (!(bandwidth_nm >= r.resolution_nm - 1e-9))
    return errorf(Code::kInvalidArgument, "bandwidth {} nm below the source's {} nm resolution", bandwidth_nm,
                  r.resolution_nm);
  if (!(intensity >= 0.0 && intensity <= 1.0))
    return errorf(Code::kOutOfRange, "intensity {} outside [0, 1]", intensity);
  MVHSI_RETURN_IF_ERROR(command(fmt::format("band {:.1f} nm", centre_nm)));
  std::lock_guard lock(mutex_);
  centre_nm_ = centre_nm;
  bandwidth_nm_ = bandwidth_nm;
  intensity_ = intensity;
  custom_spectrum_ = false;
  spectrum_ = gaussianBand(centre_nm, bandwidth_nm, intensity, r.min_nm, r.max_nm);
  publish();
  return OkStatus();
}

Status SimLightSource::setSpectrum(const Spectrum& spectrum) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const LightSourceRange& r = config_.range;
  if (spectrum.empty() || spectrum.step_nm <= 0)
    return error(Code::kInvalidArgument, "empty spectrum or non-positive step");
  if (spectrum.start_nm < r.min_nm - 1e-9 || spectrum.endNm() > r.max_nm + 1e-9)
    return errorf(Code::kOutOfRange, "spectrum {}–{} nm exceeds the source's range [{}, {}] nm",
                  spectrum.start_nm, spectrum.endNm(), r.min_nm, r.max_nm);
  for (double v : spectrum.values)
    if (!(v >= 0.0 && v <= 1.0))
      return errorf(Code::kOutOfRange, "spectrum value {} outside [0, 1] (relative power)", v);
  MVHSI_RETURN_IF_ERROR(command("spectrum upload"));
  std::lock_guard lock(mutex_);
  spectrum_ = spectrum;
  custom_spectrum_ = true;
  publish();
  return OkStatus();
}

std::array<double, 3> SimLightSource::currentBand() const {
  std::lock_guard lock(mutex_);
  return {centre_nm_, bandwidth_nm_, intensity_};
}

Status SimLightSource::setOutput(bool on) {
  MVHSI_RETURN_IF_ERROR(command(on ? "shutter open" : "shutter close"));
  std::lock_guard lock(mutex_);
  on_ = on;
  publish();
  return OkStatus();
}

void SimLightSource::registerProperties() {
  PropertySet& p = properties();
  const LightSourceRange& r = config_.range;
  // The band's three numbers (centre, FWHM, intensity): each property sets one and keeps the other two.
  struct BandProperty {
    const char* name;
    const char* unit;
    const char* description;
    double min, max;
  };
  const BandProperty band[3] = {{"centre_nm", "nm", "band centre", r.min_nm, r.max_nm},
                                {"bandwidth_nm", "nm", "band FWHM", r.resolution_nm, r.max_nm - r.min_nm},
                                {"intensity", "", "relative intensity", 0.0, 1.0}};
  for (size_t which = 0; which < 3; ++which) {
    p.add(
        {.name = band[which].name,
         .type = PropertyType::Double,
         .unit = band[which].unit,
         .description = band[which].description,
         .min = band[which].min,
         .max = band[which].max},
        [this, which] { return PropertyValue(currentBand()[which]); },
        [this, which](const PropertyValue& v) {
          std::array<double, 3> b = currentBand();
          b[which] = std::get<double>(v);
          return setBand(b[0], b[1], b[2]);
        });
  }
  p.add(
      {.name = "custom_spectrum", .type = PropertyType::Bool, .description = "emitting an uploaded spectrum"},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(custom_spectrum_);
      });
  p.add(
      {.name = "switching_ms",
       .type = PropertyType::Double,
       .unit = "ms",
       .description = "time until a new band is stable",
       .min = 0.0,
       .max = 10000.0},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(switchingMs());
      },
      [this](const PropertyValue& v) {
        setSwitchingMs(std::get<double>(v));
        return OkStatus();
      });
}

}  // namespace mvhsi::drivers
