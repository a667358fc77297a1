// SPDX-License-Identifier: Apache-2.0
// Simulated liquid-crystal tunable filter (default: CRi VariSpec VIS, 400–720 nm, 7 nm FWHM) on a motorised
// slide. A tuning command takes command_ms (the serial round trip) and the filter settles settle_ms later;
// until then the SimWorld keeps the previous passband, so an exposure started too early records the wrong
// band. Faults (sim_fault*), counted per tuning command: timeout (the controller does not answer within
// answer_timeout_ms), disconnect.
#pragma once

#include <mutex>

#include "drivers/simulation/sim_device.h"
#include "drivers/tunable_filter/tunable_filter.h"

namespace mvhsi::drivers {

struct SimTunableFilterConfig : simulation::SimDeviceConfig {
  SimTunableFilterConfig() : SimDeviceConfig{"lctf", "CRi VariSpec VIS-07 (simulated)", "SIM-LCTF-0001"} {}
  FilterRange range;                 // 400–720 nm, 7 nm
  double peak_transmission = 0.4;    // LCTFs pass well under half the light
  double settle_ms = 50.0;           // typical VIS settle (VariSpec manual: 50–150 ms)
  double command_ms = 5.0;           // serial command round trip
  double answer_timeout_ms = 600.0;  // how long before a silent controller counts as timed out
  double initial_nm = 550.0;
};

class SimTunableFilter final : public simulation::SimDevice<TunableFilter> {
 public:
  SimTunableFilter(SimTunableFilterConfig config, simulation::SimWorld& world, Clock& clock);
  ~SimTunableFilter() override { close(); }

  FilterRange range() const override { return config_.range; }
  Status setWavelength(double nm) override;
  StatusOr<double> wavelength() override;
  StatusOr<bool> busy() override;
  std::chrono::nanoseconds typicalSettle() const override;
  Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Passband passband(double nm) const override;
  bool hasSlide() const override { return true; }
  Status setInPath(bool in_path) override;
  bool inPath() const override { return world_.filterMounted(); }

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;
  void registerProperties();

  SimTunableFilterConfig config_;
  mutable std::mutex mutex_;
  double wavelength_nm_;
  Clock::TimePoint settled_at_{};
};

}  // namespace mvhsi::drivers
