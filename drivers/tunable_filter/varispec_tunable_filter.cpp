// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/varispec_tunable_filter.h"

#include <cmath>

namespace mvhsi::drivers {

using Code = absl::StatusCode;
using transport::OpenPhase;

namespace {

Clock::Duration fromMs(double ms) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double, std::milli>(ms));
}

DeviceInfo infoFor(const VarispecConfig& c) {
  return DeviceInfo{.id = c.id,
                    .kind = DeviceKind::TunableFilter,
                    .backend = "varispec",
                    .model = c.model,
                    .serial = "",
                    .firmware = ""};
}

}  // namespace

VarispecTunableFilter::VarispecTunableFilter(VarispecConfig config, Clock& clock,
                                             transport::SerialPortOpener opener)
    : DeviceBase(infoFor(config)),
      config_(std::move(config)),
      clock_(clock),
      session_(clock, config_.endpoint, std::move(opener), who(), [this](DeviceState s) { setState(s); }),
      protocol_(session_.link(), clock, who(), config_.timing),
      range_(config_.range),
      commanded_nm_((config_.range.min_nm + config_.range.max_nm) / 2) {
  registerProperties();
}

VarispecTunableFilter::~VarispecTunableFilter() { close(); }

Status VarispecTunableFilter::doOpen(std::stop_token cancel) {
  return session_.open(cancel, [this](std::stop_token c) { return start(c); });
}

Status VarispecTunableFilter::start(std::stop_token cancel) {
  // A previous client may have left half a command in the controller's buffer.
  MVHSI_RETURN_IF_ERROR(protocol_.clearBuffer());
  MVHSI_RETURN_IF_ERROR(protocol_.initialise(
      [this](VarispecInitPhase p) {
        session_.setPhase(p == VarispecInitPhase::Initialising ? OpenPhase::Initialising
                          : p == VarispecInitPhase::Exercising ? OpenPhase::Exercising
                                                               : OpenPhase::Connecting);
      },
      cancel));
  MVHSI_ASSIGN_OR_RETURN(VarispecVersion version, protocol_.version());
  MVHSI_ASSIGN_OR_RETURN(std::optional<double> nm, protocol_.wavelength());
  std::lock_guard lock(state_mutex_);
  range_.min_nm = version.min_nm;
  range_.max_nm = version.max_nm;
  serial_ = version.serial;
  firmware_ = version.firmware;
  commanded_nm_ = nm.value_or((version.min_nm + version.max_nm) / 2);
  settled_at_ = clock_.now();
  sequence_armed_ = false;
  return OkStatus();
}

// Nothing to make safe on a filter: the line is simply let go.
void VarispecTunableFilter::doClose() noexcept { session_.close(); }

FilterRange VarispecTunableFilter::range() const {
  std::lock_guard lock(state_mutex_);
  return range_;
}

Status VarispecTunableFilter::checkRange(double nm) const {
  const FilterRange r = range();
  if (!(nm >= r.min_nm && nm <= r.max_nm))
    return errorf(Code::kOutOfRange, "wavelength {} nm outside the filter's range [{}, {}] nm", nm, r.min_nm,
                  r.max_nm);
  return OkStatus();
}

Status VarispecTunableFilter::setWavelength(double nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(checkRange(nm));
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  {
    std::lock_guard lock(state_mutex_);
    if (sequence_armed_)
      return error(Code::kFailedPrecondition,
                   "a hardware-stepped sequence is armed (TTL Sync): disarm it before tuning by command");
  }
  MVHSI_RETURN_IF_ERROR(check(protocol_.tune(nm)));
  std::lock_guard lock(state_mutex_);
  commanded_nm_ = nm;
  settled_at_ = clock_.now() + fromMs(config_.settle_ms);
  return OkStatus();
}

StatusOr<double> VarispecTunableFilter::wavelength() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  {
    std::lock_guard lock(state_mutex_);
    if (!sequence_armed_) return commanded_nm_;
  }
  // Stepping on sync pulses: only the controller knows where it is.
  std::lock_guard io(session_.io());
  auto nm = protocol_.wavelength();
  MVHSI_RETURN_IF_ERROR(check(nm.status()));
  if (!nm->has_value()) return error(Code::kFailedPrecondition, "the controller cannot tune (W*)");
  return **nm;
}

StatusOr<bool> VarispecTunableFilter::busy() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  auto busy = protocol_.busy();
  MVHSI_RETURN_IF_ERROR(check(busy.status()));
  std::lock_guard lock(state_mutex_);
  return *busy || clock_.now() < settled_at_;
}

std::chrono::nanoseconds VarispecTunableFilter::typicalSettle() const {
  std::lock_guard lock(state_mutex_);
  return fromMs(config_.settle_ms);
}

Status VarispecTunableFilter::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const Clock::TimePoint deadline = clock_.now() + timeout;
  const std::string too_long =
      fmt::format("still tuning after {:.0f} ms", std::chrono::duration<double, std::milli>(timeout).count());
  Clock::TimePoint settled;
  {
    std::lock_guard io(session_.io());
    MVHSI_RETURN_IF_ERROR(requireOpen());
    MVHSI_RETURN_IF_ERROR(check(protocol_.waitIdle(deadline, config_.timing.busy_poll, cancel, too_long)));
    // A command that waited behind a busy filter shows its error only now.
    MVHSI_RETURN_IF_ERROR(check(protocol_.checkError("tuning")));
    std::lock_guard lock(state_mutex_);
    settled = settled_at_;
  }
  // The liquid crystals settle after the controller is done: the configured settle time, no device signal.
  if (settled > deadline) {
    if (!clock_.sleepUntil(deadline, cancel)) return error(Code::kAborted, "settling cancelled");
    return errorf(Code::kDeadlineExceeded, "still settling (settle_ms {}) after {:.0f} ms", config_.settle_ms,
                  std::chrono::duration<double, std::milli>(timeout).count());
  }
  if (settled > clock_.now() && !clock_.sleepUntil(settled, cancel))
    return error(Code::kAborted, "settling cancelled");
  return OkStatus();
}

Passband VarispecTunableFilter::passband(double nm) const {
  std::lock_guard lock(state_mutex_);
  return Passband{.centre_nm = nm, .fwhm_nm = range_.fwhm_nm, .peak_transmission = config_.peak_transmission};
}

Status VarispecTunableFilter::armSequence(const std::vector<double>& wavelengths_nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (wavelengths_nm.empty() || wavelengths_nm.size() > 128)
    return errorf(Code::kInvalidArgument, "a palette holds 1 to 128 bands, got {}", wavelengths_nm.size());
  for (double nm : wavelengths_nm) MVHSI_RETURN_IF_ERROR(checkRange(nm));
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(check(protocol_.loadPalette(wavelengths_nm)));
  MVHSI_RETURN_IF_ERROR(check(protocol_.armPaletteSync()));
  std::lock_guard lock(state_mutex_);
  sequence_armed_ = true;
  commanded_nm_ = wavelengths_nm.front();
  settled_at_ = clock_.now() + fromMs(config_.settle_ms);
  return OkStatus();
}

Status VarispecTunableFilter::disarmSequence() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(check(protocol_.disarmSync()));
  auto nm = protocol_.wavelength();
  MVHSI_RETURN_IF_ERROR(check(nm.status()));
  std::lock_guard lock(state_mutex_);
  sequence_armed_ = false;
  if (nm->has_value()) commanded_nm_ = **nm;
  return OkStatus();
}

void VarispecTunableFilter::registerProperties() {
  PropertySet& p = properties();
  auto cached = [this](auto read) {
    return [this, read] {
      std::lock_guard lock(state_mutex_);
      return PropertyValue(read());
    };
  };
  p.add({.name = "wavelength_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         // No min/max: the device range is known only after open (min_nm, max_nm); setWavelength checks.
         .description = "centre wavelength of the passband (last commanded)"},
        cached([this] { return commanded_nm_; }),
        [this](const PropertyValue& v) { return setWavelength(std::get<double>(v)); });
  p.add({.name = "min_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = "shortest wavelength (V?)",
         .read_only = true},
        cached([this] { return range_.min_nm; }));
  p.add({.name = "max_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = "longest wavelength (V?)",
         .read_only = true},
        cached([this] { return range_.max_nm; }));
  p.add({.name = "fwhm_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = "passband FWHM",
         .read_only = true},
        cached([this] { return range_.fwhm_nm; }));
  p.add({.name = "settle_ms",
         .type = PropertyType::Double,
         .unit = "ms",
         .description = "settle time after a wavelength change (the controller reports none)",
         .min = 0.0,
         .max = 10000.0},
        cached([this] { return config_.settle_ms; }), [this](const PropertyValue& v) {
          std::lock_guard lock(state_mutex_);
          config_.settle_ms = std::get<double>(v);
          return OkStatus();
        });
  p.add({.name = "settling",
         .type = PropertyType::Bool,
         .description = "within the settle time of a change",
         .read_only = true},
        cached([this] { return clock_.now() < settled_at_; }));
  p.add({.name = "sequence_armed",
         .type = PropertyType::Bool,
         .description = "stepping through the palette on TTL Sync pulses",
         .read_only = true},
        cached([this] { return sequence_armed_; }));
  p.add({.name = "device_serial",
         .type = PropertyType::String,
         .description = "serial number (V?)",
         .read_only = true},
        cached([this] { return serial_; }));
  p.add({.name = "firmware",
         .type = PropertyType::String,
         .description = "firmware revision (V?)",
         .read_only = true},
        cached([this] { return firmware_; }));
  transport::addSerialProperties(p, session_.endpoint(), session_.status());
}

}  // namespace mvhsi::drivers
