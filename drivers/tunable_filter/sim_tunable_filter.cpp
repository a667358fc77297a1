// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/sim_tunable_filter.h"

namespace mvhsi::drivers {

using simulation::Fault;
using simulation::fromMs;
using Code = absl::StatusCode;

SimTunableFilter::SimTunableFilter(SimTunableFilterConfig config, simulation::SimWorld& world, Clock& clock)
    : SimDevice(config, DeviceKind::TunableFilter, world, clock, /*frames=*/false),
      config_(std::move(config)),
      wavelength_nm_(config_.initial_nm) {
  registerProperties();
}

Status SimTunableFilter::doOpen(std::stop_token) {
  std::lock_guard lock(mutex_);
  if (wavelength_nm_ < config_.range.min_nm || wavelength_nm_ > config_.range.max_nm)
    wavelength_nm_ = (config_.range.min_nm + config_.range.max_nm) / 2;
  settled_at_ = clock_.now();
  world_.setFilter(passband(wavelength_nm_));
  return OkStatus();
}

void SimTunableFilter::doClose() noexcept {
  // A closed (unpowered) LC filter still sits in the path but passes no defined band: treat it as absent.
  world_.setFilter(std::nullopt);
}

Passband SimTunableFilter::passband(double nm) const {
  return Passband{
      .centre_nm = nm, .fwhm_nm = config_.range.fwhm_nm, .peak_transmission = config_.peak_transmission};
}

Status SimTunableFilter::setWavelength(double nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (!(nm >= config_.range.min_nm && nm <= config_.range.max_nm))
    return errorf(Code::kOutOfRange, "wavelength {} nm outside the filter's range [{}, {}] nm", nm,
                  config_.range.min_nm, config_.range.max_nm);
  const std::string command = fmt::format("W {:.3f}", nm);
  switch (nextFault()) {
    case Fault::Disconnect:
      return disconnect(fmt::format("serial port closed while sending '{}' (simulated disconnect)", command));
    case Fault::Timeout:
      spendMs(config_.answer_timeout_ms);
      return errorf(Code::kDeadlineExceeded, "controller did not answer '{}' within {:.0f} ms (simulated)",
                    command, config_.answer_timeout_ms);
    default:
      break;
  }
  spendMs(config_.command_ms);
  std::lock_guard lock(mutex_);
  wavelength_nm_ = nm;
  settled_at_ = clock_.now() + latencyMs(config_.settle_ms);
  world_.setFilter(passband(nm), settled_at_);
  return OkStatus();
}

StatusOr<double> SimTunableFilter::wavelength() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(mutex_);
  return wavelength_nm_;
}

StatusOr<bool> SimTunableFilter::busy() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(mutex_);
  return clock_.now() < settled_at_;
}

std::chrono::nanoseconds SimTunableFilter::typicalSettle() const { return latencyMs(config_.settle_ms); }

Status SimTunableFilter::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  Clock::TimePoint settled;
  {
    std::lock_guard lock(mutex_);
    settled = settled_at_;
  }
  return waitSettledWithin(settled, timeout, std::move(cancel), "settling", "still settling");
}

Status SimTunableFilter::setInPath(bool in_path) {
  world_.setFilterMounted(in_path);
  return OkStatus();
}

void SimTunableFilter::registerProperties() {
  PropertySet& p = properties();
  p.add(
      {.name = "wavelength_nm",
       .type = PropertyType::Double,
       .unit = "nm",
       .description = "centre wavelength of the passband",
       .min = config_.range.min_nm,
       .max = config_.range.max_nm},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(wavelength_nm_);
      },
      [this](const PropertyValue& v) { return setWavelength(std::get<double>(v)); });
  p.add({.name = "fwhm_nm", .type = PropertyType::Double, .unit = "nm", .description = "passband FWHM"},
        [this] { return PropertyValue(config_.range.fwhm_nm); });
  p.add({.name = "busy", .type = PropertyType::Bool, .description = "still settling after a change"}, [this] {
    std::lock_guard lock(mutex_);
    return PropertyValue(clock_.now() < settled_at_);
  });
  p.add(
      {.name = "settle_ms",
       .type = PropertyType::Double,
       .unit = "ms",
       .description = "settle time after a wavelength change",
       .min = 0.0,
       .max = 10000.0},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(config_.settle_ms);
      },
      [this](const PropertyValue& v) {
        std::lock_guard lock(mutex_);
        config_.settle_ms = std::get<double>(v);
        return OkStatus();
      });
  // The slide: OL490 mode takes the filter out of the camera's path.
  p.add(
      {.name = "in_path",
       .type = PropertyType::Bool,
       .description = "filter mounted in front of the spectral camera (off in OL490 mode)"},
      [this] { return PropertyValue(inPath()); },
      [this](const PropertyValue& v) { return setInPath(std::get<bool>(v)); });
}

}  // namespace mvhsi::drivers
