// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/lctf_state.h"

namespace mvhsi::drivers {

using Code = absl::StatusCode;

namespace {

Clock::Duration fromMs(double ms) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double, std::milli>(ms));
}

}  // namespace

LctfState::LctfState(const DeviceCore& core, Clock& clock, FilterRange range, double settle_ms,
                     double peak_transmission)
    : core_(core),
      clock_(clock),
      peak_transmission_(peak_transmission),
      range_(range),
      settle_ms_(settle_ms),
      commanded_nm_((range.min_nm + range.max_nm) / 2) {}

void LctfState::opened(const LctfOpened& o) {
  std::lock_guard lock(mutex_);
  range_.min_nm = o.min_nm;
  range_.max_nm = o.max_nm;
  serial_ = o.serial;
  firmware_ = o.firmware;
  commanded_nm_ = o.wavelength_nm;
  settled_at_ = clock_.now();
  armed_ = false;
}

FilterRange LctfState::range() const {
  std::lock_guard lock(mutex_);
  return range_;
}

Status LctfState::checkRange(double nm) const {
  const FilterRange r = range();
  if (!(nm >= r.min_nm && nm <= r.max_nm))
    return core_.errorf(Code::kOutOfRange, "wavelength {} nm outside the filter's range [{}, {}] nm", nm,
                        r.min_nm, r.max_nm);
  return OkStatus();
}

Status LctfState::checkSequence(const std::vector<double>& nm, size_t max_steps, std::string_view holder,
                                std::string_view steps) const {
  if (nm.empty() || nm.size() > max_steps)
    return core_.errorf(Code::kInvalidArgument, "{} holds 1 to {} {}, got {}", holder, max_steps, steps,
                        nm.size());
  for (double w : nm) MVHSI_RETURN_IF_ERROR(checkRange(w));
  return OkStatus();
}

Status LctfState::refuseWhileArmed(std::string_view how) const {
  if (armed())
    return core_.errorf(Code::kFailedPrecondition,
                        "a triggered sequence is armed ({}): disarm it before tuning by command", how);
  return OkStatus();
}

bool LctfState::armed() const {
  std::lock_guard lock(mutex_);
  return armed_;
}

std::optional<double> LctfState::commandedUnlessArmed() const {
  std::lock_guard lock(mutex_);
  if (armed_) return std::nullopt;
  return commanded_nm_;
}

void LctfState::tuned(double nm, bool armed) {
  std::lock_guard lock(mutex_);
  commanded_nm_ = nm;
  armed_ = armed;
  settled_at_ = clock_.now() + fromMs(settle_ms_);
}

void LctfState::disarmed(std::optional<double> nm) {
  std::lock_guard lock(mutex_);
  armed_ = false;
  if (nm) commanded_nm_ = *nm;
}

bool LctfState::settling() const {
  std::lock_guard lock(mutex_);
  return clock_.now() < settled_at_;
}

std::chrono::nanoseconds LctfState::typicalSettle() const {
  std::lock_guard lock(mutex_);
  return fromMs(settle_ms_);
}

Status LctfState::waitSettled(Clock::TimePoint deadline, std::chrono::nanoseconds timeout,
                              std::stop_token cancel) const {
  Clock::TimePoint settled;
  double settle_ms;
  {
    std::lock_guard lock(mutex_);
    settled = settled_at_;
    settle_ms = settle_ms_;
  }
  if (settled > deadline) {
    if (!clock_.sleepUntil(deadline, cancel)) return core_.error(Code::kAborted, "settling cancelled");
    return core_.errorf(Code::kDeadlineExceeded, "still settling (settle_ms {}) after {:.0f} ms", settle_ms,
                        std::chrono::duration<double, std::milli>(timeout).count());
  }
  if (settled > clock_.now() && !clock_.sleepUntil(settled, cancel))
    return core_.error(Code::kAborted, "settling cancelled");
  return OkStatus();
}

Passband LctfState::passband(double nm) const {
  std::lock_guard lock(mutex_);
  return Passband{.centre_nm = nm, .fwhm_nm = range_.fwhm_nm, .peak_transmission = peak_transmission_};
}

void LctfState::addProperties(PropertySet& p, std::function<Status(double)> tune,
                              const LctfPropertyWords& words) {
  auto cached = [this](auto read) {
    return [this, read] {
      std::lock_guard lock(mutex_);
      return PropertyValue(read());
    };
  };
  p.add({.name = "wavelength_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         // No min/max: the device range is known only after open (min_nm, max_nm); setWavelength checks.
         .description = "centre wavelength of the passband (last commanded)"},
        cached([this] { return commanded_nm_; }),
        [tune = std::move(tune)](const PropertyValue& v) { return tune(std::get<double>(v)); });
  p.add({.name = "min_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = fmt::format("shortest wavelength ({})", words.range_query),
         .read_only = true},
        cached([this] { return range_.min_nm; }));
  p.add({.name = "max_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = fmt::format("longest wavelength ({})", words.range_query),
         .read_only = true},
        cached([this] { return range_.max_nm; }));
  p.add({.name = "fwhm_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = words.fwhm_what,
         .read_only = true},
        cached([this] { return range_.fwhm_nm; }));
  p.add({.name = "settle_ms",
         .type = PropertyType::Double,
         .unit = "ms",
         .description = "settle time after a wavelength change (the controller reports none)",
         .min = 0.0,
         .max = 10000.0},
        cached([this] { return settle_ms_; }), [this](const PropertyValue& v) {
          std::lock_guard lock(mutex_);
          settle_ms_ = std::get<double>(v);
          return OkStatus();
        });
  p.add({.name = "settling",
         .type = PropertyType::Bool,
         .description = "within the settle time of a change",
         .read_only = true},
        cached([this] { return clock_.now() < settled_at_; }));
  p.add({.name = "sequence_armed",
         .type = PropertyType::Bool,
         .description = words.sequence_what,
         .read_only = true},
        cached([this] { return armed_; }));
  p.add({.name = "device_serial",
         .type = PropertyType::String,
         .description = fmt::format("{} ({})", words.serial_what, words.identity_query),
         .read_only = true},
        cached([this] { return serial_; }));
  p.add({.name = "firmware",
         .type = PropertyType::String,
         .description = fmt::format("firmware version ({})", words.identity_query),
         .read_only = true},
        cached([this] { return firmware_; }));
}

}  // namespace mvhsi::drivers
