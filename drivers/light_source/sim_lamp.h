// SPDX-License-Identifier: Apache-2.0
// Simulated broadband lamp (a halogen ring light, used with the LCTF): a Planck spectrum at
// colour_temperature_k, normalised to 1 at its maximum over 380–780 nm; on/off only (setBand/setSpectrum
// return FailedPrecondition); switching (warm-up/cool-down) takes switching_ms. Faults: timeout, disconnect,
// counted per setOutput.
#pragma once

#include "drivers/light_source/sim_light.h"

namespace mvhsi::drivers {

struct SimLampConfig : simulation::SimDeviceConfig {
  SimLampConfig() : SimDeviceConfig("lamp", "Halogen ring light 150 W (simulated)", "SIM-LAMP-0001") {}
  double colour_temperature_k = 3200.0;
  double switching_ms = 300.0;
};

class SimLamp final : public simulation::SimLight {
 public:
  SimLamp(SimLampConfig config, simulation::SimWorld& world, Clock& clock);
  ~SimLamp() override { close(); }

  LightSourceRange range() const override;
  Status setBand(double centre_nm, double bandwidth_nm, double intensity = 1.0) override;
  Status setSpectrum(const Spectrum& spectrum) override;
  Status setOutput(bool on) override;

  // Planck radiance at `nm` for `kelvin`, normalised to its maximum over [380, 780] nm.
  static Spectrum planckSpectrum(double kelvin);

 private:
  Status doOpen(std::stop_token cancel) override;

  SimLampConfig config_;
};

}  // namespace mvhsi::drivers
