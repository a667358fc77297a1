// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/sim_lamp.h"

#include <algorithm>
#include <cmath>

namespace mvhsi::drivers {

using simulation::Fault;
using Code = absl::StatusCode;

Spectrum SimLamp::planckSpectrum(double kelvin) {
  constexpr double h = 6.62607015e-34, c = 2.99792458e8, k = 1.380649e-23;
  Spectrum s;
  s.start_nm = 380.0;
  s.step_nm = 1.0;
  for (double nm = 380.0; nm <= 780.0; nm += 1.0) {
    const double l = nm * 1e-9;
    s.values.push_back(1.0 / (std::pow(l, 5) * (std::exp(h * c / (l * k * kelvin)) - 1.0)));
  }
  const double peak = *std::max_element(s.values.begin(), s.values.end());
  for (double& v : s.values) v /= peak;
  return s;
}

SimLamp::SimLamp(SimLampConfig config, simulation::SimWorld& world, Clock& clock)
    : SimLight(config, world, clock, config.switching_ms, "lamp on", "warm-up"), config_(std::move(config)) {
  spectrum_ = planckSpectrum(config_.colour_temperature_k);
  properties().add({.name = "colour_temperature_k",
                    .type = PropertyType::Double,
                    .unit = "K",
                    .description = "correlated colour temperature"},
                   [this] { return PropertyValue(config_.colour_temperature_k); });
}

LightSourceRange SimLamp::range() const {
  return LightSourceRange{.min_nm = 380.0, .max_nm = 780.0, .resolution_nm = 400.0, .tunable = false};
}

Status SimLamp::doOpen(std::stop_token) {
  std::lock_guard lock(mutex_);
  on_ = false;
  settled_at_ = clock_.now();
  world_.setEmission(info().id, Spectrum{});
  return OkStatus();
}

Status SimLamp::setBand(double, double, double) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  return error(Code::kFailedPrecondition,
               "a broadband lamp cannot select a band (use the LCTF or the OL490)");
}

Status SimLamp::setSpectrum(const Spectrum&) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  return error(Code::kFailedPrecondition, "a broadband lamp cannot shape its spectrum");
}

Status SimLamp::setOutput(bool on) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  switch (nextFault()) {
    case Fault::Disconnect:
      return disconnect("power controller vanished (simulated disconnect)");
    case Fault::Timeout:
      return error(Code::kDeadlineExceeded, "power controller did not acknowledge (simulated timeout)");
    default:
      break;
  }
  std::lock_guard lock(mutex_);
  if (on_ == on) return OkStatus();  // nothing switches, nothing to wait for
  on_ = on;
  publish();
  return OkStatus();
}

}  // namespace mvhsi::drivers
