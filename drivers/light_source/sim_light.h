// SPDX-License-Identifier: Apache-2.0
// What the simulated light sources (SimLamp, SimLightSource) share: the output switch, the emission they
// publish to the SimWorld (in effect once the switching time has passed, the previous light until then),
// waitSettled, and what they report when off (no light over their range). Closing switches the light off.
#pragma once

#include <mutex>
#include <string>

#include "drivers/light_source/light_source.h"
#include "drivers/simulation/sim_device.h"

namespace mvhsi::drivers::simulation {

class SimLight : public SimDevice<LightSource> {
 public:
  StatusOr<bool> outputOn() override;
  std::chrono::nanoseconds switchingTime() const override;
  Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Spectrum emittedSpectrum() const override;

 protected:
  // `output`: the description of the output_on property; `settling`: what waitSettled waits for (messages).
  SimLight(const SimDeviceConfig& config, SimWorld& world, Clock& clock, double switching_ms,
           std::string output, std::string settling);

  void doClose() noexcept override;
  // Tells the world what is emitted from now on (spectrum_ while on_, nothing while off), in effect after
  // the switching time. mutex_ held.
  void publish();
  double switchingMs() const;  // mutex_ held
  void setSwitchingMs(double ms);

  mutable std::mutex mutex_;
  Spectrum spectrum_;  // what is emitted while on
  bool on_ = false;
  Clock::TimePoint settled_at_{};

 private:
  double switching_ms_;
  const std::string settling_;
};

}  // namespace mvhsi::drivers::simulation
