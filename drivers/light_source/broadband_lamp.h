// SPDX-License-Identifier: Apache-2.0
// What the real broadband lamps (gpio relay, manual) share: on/off only (setBand / setSpectrum →
// FailedPrecondition, range().tunable false), the recorded spectrum (Planck at the configured colour
// temperature, as the simulated lamp's: a real lamp reports none), and waiting for a switch to settle on the
// injected clock.
#pragma once

#include <mutex>

#include "core/base/clock.h"
#include "drivers/common/device_base.h"
#include "drivers/light_source/light_source.h"

namespace mvhsi::drivers {

class BroadbandLamp : public DeviceBase<LightSource> {
 public:
  LightSourceRange range() const override;
  Status setBand(double centre_nm, double bandwidth_nm, double intensity = 1.0) override;
  Status setSpectrum(const Spectrum& spectrum) override;
  StatusOr<bool> outputOn() override;
  Spectrum emittedSpectrum() const override;

 protected:
  BroadbandLamp(DeviceInfo info, double colour_temperature_k, Clock& clock);

  // Waits until `settled`; past `timeout` waits it out and returns DeadlineExceeded; Aborted on `cancel`.
  Status waitUntilSettled(Clock::TimePoint settled, Clock::Duration timeout, std::stop_token cancel);
  void registerColourTemperature(double kelvin);

  Clock& clock_;
  mutable std::mutex mutex_;  // guards on_ and settled_at_ (and the backend's own state)
  bool on_ = false;
  Clock::TimePoint settled_at_{};

 private:
  Spectrum spectrum_;
};

Clock::Duration fromMilliseconds(double ms);

}  // namespace mvhsi::drivers
