// SPDX-License-Identifier: Apache-2.0
// Simulated broadband lamp (a halogen ring light, used with the LCTF): a Planck spectrum at
// colour_temperature_k, normalised to 1 at its maximum over 380–780 nm; on/off only (setBand/setSpectrum
// return FailedPrecondition); switching (warm-up/cool-down) takes switching_ms. Faults: timeout, disconnect,
// counted per setOutput.
#pragma once

#include <mutex>

#include "drivers/common/device_core.h"
#include "drivers/light_source/light_source.h"
#include "drivers/simulation/fault_injector.h"
#include "drivers/simulation/scene_renderer.h"

namespace mvhsi::drivers {

struct SimLampConfig {
  std::string id = "lamp";
  std::string model = "Halogen ring light 150 W (simulated)";
  std::string serial = "SIM-LAMP-0001";
  double colour_temperature_k = 3200.0;
  double switching_ms = 300.0;
  bool zero_latency = false;
  simulation::Fault fault = simulation::Fault::None;
  int64_t fault_after = 0;
  bool fault_repeat = false;
};

class SimLamp final : public LightSource {
 public:
  SimLamp(SimLampConfig config, simulation::SimWorld& world, Clock& clock);
  ~SimLamp() override;

  const DeviceInfo& info() const override { return core_.info(); }
  DeviceState state() const override { return core_.state(); }
  Status open() override;
  void close() noexcept override;
  PropertySet& properties() override { return core_.properties(); }
  const PropertySet& properties() const override { return core_.properties(); }

  LightSourceRange range() const override;
  Status setBand(double centre_nm, double bandwidth_nm, double intensity = 1.0) override;
  Status setSpectrum(const Spectrum& spectrum) override;
  Status setOutput(bool on) override;
  StatusOr<bool> outputOn() override;
  std::chrono::nanoseconds switchingTime() const override;
  Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Spectrum emittedSpectrum() const override;

  simulation::FaultInjector& faults() { return faults_; }

  // Planck radiance at `nm` for `kelvin`, normalised to its maximum over [380, 780] nm.
  static Spectrum planckSpectrum(double kelvin);

 private:
  void registerProperties();

  SimLampConfig config_;
  simulation::SimWorld& world_;
  Clock& clock_;
  DeviceCore core_;
  simulation::FaultInjector faults_{false};
  mutable std::mutex mutex_;
  Spectrum spectrum_;
  bool on_ = false;
  Clock::TimePoint settled_at_{};
};

}  // namespace mvhsi::drivers
