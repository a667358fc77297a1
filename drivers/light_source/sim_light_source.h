// SPDX-License-Identifier: Apache-2.0
// Simulated tunable light source (default: OL490 agile light source, 380–780 nm, 2 nm resolution). Emits a
// Gaussian band or an arbitrary spectrum into the rig's SimWorld; a change takes effect switching_ms after
// the command (until then the previous light stays on). Faults (sim_fault*), counted per
// setBand/setSpectrum/setOutput: timeout (the command is not acknowledged), disconnect.
#pragma once

#include <array>

#include "drivers/light_source/sim_light.h"

namespace mvhsi::drivers {

struct SimLightSourceConfig : simulation::SimDeviceConfig {
  SimLightSourceConfig() : SimDeviceConfig("ol490", "Gooch & Housego OL490 (simulated)", "SIM-OL490-0001") {}
  LightSourceRange range;      // 380–780 nm, 2 nm
  double switching_ms = 50.0;  // unknown for the real OL490 (devices.md); configurable
  double command_ms = 10.0;    // USB command round trip
  double answer_timeout_ms = 1000.0;
};

class SimLightSource final : public simulation::SimLight {
 public:
  SimLightSource(SimLightSourceConfig config, simulation::SimWorld& world, Clock& clock);
  ~SimLightSource() override { close(); }

  LightSourceRange range() const override { return config_.range; }
  Status setBand(double centre_nm, double bandwidth_nm, double intensity = 1.0) override;
  Status setSpectrum(const Spectrum& spectrum) override;
  Status setOutput(bool on) override;

 private:
  Status doOpen(std::stop_token cancel) override;
  Status command(std::string_view what);      // fault check + command latency
  std::array<double, 3> currentBand() const;  // centre, FWHM, intensity
  void registerProperties();

  const SimLightSourceConfig config_;
  double centre_nm_ = 550.0, bandwidth_nm_ = 10.0, intensity_ = 1.0;  // mutex_
  bool custom_spectrum_ = false;                                      // mutex_
};

// A Gaussian band on a 0.5 nm grid spanning ±3 FWHM, clipped to [lo, hi].
Spectrum gaussianBand(double centre_nm, double fwhm_nm, double peak, double lo_nm, double hi_nm);

}  // namespace mvhsi::drivers
