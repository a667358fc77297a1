// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/broadband_lamp.h"

#include <algorithm>

#include "drivers/light_source/sim_lamp.h"

namespace mvhsi::drivers {

using Code = absl::StatusCode;

Clock::Duration fromMilliseconds(double ms) {
  return std::chrono::duration_cast<Clock::Duration>(
      std::chrono::duration<double, std::milli>(std::max(ms, 0.0)));
}

BroadbandLamp::BroadbandLamp(DeviceInfo info, double colour_temperature_k, Clock& clock)
    : DeviceBase<LightSource>(std::move(info)),
      clock_(clock),
      spectrum_(SimLamp::planckSpectrum(colour_temperature_k)) {
  registerColourTemperature(colour_temperature_k);
}

void BroadbandLamp::registerColourTemperature(double kelvin) {
  properties().add({.name = "colour_temperature_k",
                    .type = PropertyType::Double,
                    .unit = "K",
                    .description = "correlated colour temperature (configured)",
                    .read_only = true},
                   [kelvin] { return PropertyValue(kelvin); });
}

LightSourceRange BroadbandLamp::range() const {
  return LightSourceRange{.min_nm = 380.0, .max_nm = 780.0, .resolution_nm = 400.0, .tunable = false};
}

Status BroadbandLamp::setBand(double, double, double) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  return error(Code::kFailedPrecondition,
               "a broadband lamp cannot select a band (use the LCTF or the OL490)");
}

Status BroadbandLamp::setSpectrum(const Spectrum&) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  return error(Code::kFailedPrecondition, "a broadband lamp cannot shape its spectrum");
}

StatusOr<bool> BroadbandLamp::outputOn() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(mutex_);
  return on_;
}

Spectrum BroadbandLamp::emittedSpectrum() const {
  std::lock_guard lock(mutex_);
  Spectrum s = spectrum_;
  if (!on_) std::fill(s.values.begin(), s.values.end(), 0.0);
  return s;
}

Status BroadbandLamp::waitUntilSettled(Clock::TimePoint settled, Clock::Duration timeout,
                                       std::stop_token cancel) {
  const Clock::TimePoint deadline = clock_.now() + timeout;
  const Clock::TimePoint until = std::min(settled, deadline);
  if (cancel.stop_requested() || (until > clock_.now() && !clock_.sleepUntil(until, cancel)))
    return error(Code::kAborted, "waiting for the light to settle cancelled");
  if (settled > deadline)
    return errorf(Code::kDeadlineExceeded, "light not stable after {:.0f} ms",
                  std::chrono::duration<double, std::milli>(timeout).count());
  return OkStatus();
}

}  // namespace mvhsi::drivers
