// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/sim_light.h"

namespace mvhsi::drivers::simulation {

SimLight::SimLight(const SimDeviceConfig& config, SimWorld& world, Clock& clock, double switching_ms,
                   std::string output, std::string settling)
    : SimDevice(config, DeviceKind::LightSource, world, clock, /*frames=*/false),
      switching_ms_(switching_ms),
      settling_(std::move(settling)) {
  properties().add(
      {.name = "output_on", .type = PropertyType::Bool, .description = std::move(output)},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(on_);
      },
      [this](const PropertyValue& v) { return setOutput(std::get<bool>(v)); });
}

void SimLight::doClose() noexcept {
  std::lock_guard lock(mutex_);
  on_ = false;  // safe state: light off
  world_.setEmission(info().id, Spectrum{});
}

void SimLight::publish() {
  settled_at_ = clock_.now() + latencyMs(switching_ms_);
  world_.setEmission(info().id, on_ ? spectrum_ : Spectrum{}, settled_at_);
}

double SimLight::switchingMs() const { return switching_ms_; }

void SimLight::setSwitchingMs(double ms) {
  std::lock_guard lock(mutex_);
  switching_ms_ = ms;
}

StatusOr<bool> SimLight::outputOn() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(mutex_);
  return on_;
}

std::chrono::nanoseconds SimLight::switchingTime() const {
  std::lock_guard lock(mutex_);
  return latencyMs(switching_ms_);
}

Status SimLight::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  Clock::TimePoint settled;
  {
    std::lock_guard lock(mutex_);
    settled = settled_at_;
  }
  return waitSettledWithin(settled, timeout, std::move(cancel), settling_, "light not stable");
}

Spectrum SimLight::emittedSpectrum() const {
  const LightSourceRange r = range();
  std::lock_guard lock(mutex_);
  return on_ ? spectrum_ : darkSpectrum(r.min_nm, r.max_nm);
}

}  // namespace mvhsi::drivers::simulation
