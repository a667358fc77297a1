// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/kurios_tunable_filter.h"

namespace mvhsi::drivers {

using Code = absl::StatusCode;
using transport::OpenPhase;

namespace {

Clock::Duration fromMs(double ms) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double, std::milli>(ms));
}

DeviceInfo infoFor(const KuriosConfig& c) {
  return DeviceInfo{.id = c.id,
                    .kind = DeviceKind::TunableFilter,
                    .backend = "kurios",
                    .model = c.model,
                    .serial = "",
                    .firmware = ""};
}

}  // namespace

std::string_view toString(KuriosBandwidth bandwidth) {
  switch (bandwidth) {
    case KuriosBandwidth::Black:
      return "black";
    case KuriosBandwidth::Wide:
      return "wide";
    case KuriosBandwidth::Medium:
      return "medium";
    case KuriosBandwidth::Narrow:
      return "narrow";
  }
  return "?";
}

KuriosTunableFilter::KuriosTunableFilter(KuriosConfig config, Clock& clock,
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

KuriosTunableFilter::~KuriosTunableFilter() { close(); }

Status KuriosTunableFilter::doOpen(std::stop_token cancel) {
  return session_.open(cancel, [this](std::stop_token c) { return start(c); });
}

Status KuriosTunableFilter::start(std::stop_token cancel) {
  // The controller prints a prompt at power-up, and a previous client may have left half a command.
  MVHSI_RETURN_IF_ERROR(protocol_.flush());
  MVHSI_ASSIGN_OR_RETURN(KuriosIdentity id, protocol_.identify());
  MVHSI_ASSIGN_OR_RETURN(auto limits, protocol_.range());
  MVHSI_RETURN_IF_ERROR(protocol_.waitReady(
      [this](KuriosState s) {
        session_.setPhase(s == KuriosState::Initialising ? OpenPhase::Initialising
                          : s == KuriosState::WarmingUp  ? OpenPhase::WarmingUp
                                                         : OpenPhase::Connecting);
      },
      cancel));
  MVHSI_RETURN_IF_ERROR(protocol_.setOutputMode(KuriosOutputMode::Manual));
  MVHSI_RETURN_IF_ERROR(protocol_.setBandwidth(config_.bandwidth));
  MVHSI_ASSIGN_OR_RETURN(double nm, protocol_.wavelength());
  MVHSI_ASSIGN_OR_RETURN(double temperature, protocol_.temperature());
  std::lock_guard lock(state_mutex_);
  range_.min_nm = limits.first;
  range_.max_nm = limits.second;
  serial_ = id.head_serial;
  firmware_ = id.firmware;
  identity_ = id.text;
  commanded_nm_ = nm;
  temperature_c_ = temperature;
  settled_at_ = clock_.now();
  sequence_armed_ = false;
  return OkStatus();
}

void KuriosTunableFilter::doClose() noexcept { session_.close(); }

FilterRange KuriosTunableFilter::range() const {
  std::lock_guard lock(state_mutex_);
  return range_;
}

Status KuriosTunableFilter::checkRange(double nm) const {
  const FilterRange r = range();
  if (!(nm >= r.min_nm && nm <= r.max_nm))
    return errorf(Code::kOutOfRange, "wavelength {} nm outside the filter's range [{}, {}] nm", nm, r.min_nm,
                  r.max_nm);
  return OkStatus();
}

Status KuriosTunableFilter::setWavelength(double nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(checkRange(nm));
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  {
    std::lock_guard lock(state_mutex_);
    if (sequence_armed_)
      return error(Code::kFailedPrecondition,
                   "a triggered sequence is armed (output mode 3): disarm it before tuning by command");
  }
  MVHSI_RETURN_IF_ERROR(check(protocol_.tune(nm)));
  std::lock_guard lock(state_mutex_);
  commanded_nm_ = nm;
  settled_at_ = clock_.now() + fromMs(config_.settle_ms);
  return OkStatus();
}

StatusOr<double> KuriosTunableFilter::wavelength() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  {
    std::lock_guard lock(state_mutex_);
    if (!sequence_armed_) return commanded_nm_;
  }
  std::lock_guard io(session_.io());
  auto nm = protocol_.wavelength();
  MVHSI_RETURN_IF_ERROR(check(nm.status()));
  return *nm;
}

StatusOr<bool> KuriosTunableFilter::busy() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(state_mutex_);
  return clock_.now() < settled_at_;
}

std::chrono::nanoseconds KuriosTunableFilter::typicalSettle() const {
  std::lock_guard lock(state_mutex_);
  return fromMs(config_.settle_ms);
}

Status KuriosTunableFilter::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const Clock::TimePoint deadline = clock_.now() + timeout;
  Clock::TimePoint settled;
  {
    std::lock_guard lock(state_mutex_);
    settled = settled_at_;
  }
  if (settled > deadline) {
    if (!clock_.sleepUntil(deadline, cancel)) return error(Code::kAborted, "settling cancelled");
    return errorf(Code::kDeadlineExceeded, "still settling (settle_ms {}) after {:.0f} ms", config_.settle_ms,
                  std::chrono::duration<double, std::milli>(timeout).count());
  }
  if (settled > clock_.now() && !clock_.sleepUntil(settled, cancel))
    return error(Code::kAborted, "settling cancelled");
  return OkStatus();
}

Passband KuriosTunableFilter::passband(double nm) const {
  std::lock_guard lock(state_mutex_);
  return Passband{.centre_nm = nm, .fwhm_nm = range_.fwhm_nm, .peak_transmission = config_.peak_transmission};
}

Status KuriosTunableFilter::setBandwidth(KuriosBandwidth bandwidth) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(check(protocol_.setBandwidth(bandwidth)));
  std::lock_guard lock(state_mutex_);
  config_.bandwidth = bandwidth;
  return OkStatus();
}

Status KuriosTunableFilter::armSequence(const std::vector<double>& wavelengths_nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (wavelengths_nm.empty() || wavelengths_nm.size() > 1024)
    return errorf(Code::kInvalidArgument, "a sequence holds 1 to 1024 steps, got {}", wavelengths_nm.size());
  for (double nm : wavelengths_nm) MVHSI_RETURN_IF_ERROR(checkRange(nm));
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(check(protocol_.setOutputMode(KuriosOutputMode::Manual)));
  MVHSI_RETURN_IF_ERROR(
      check(protocol_.loadSequence(wavelengths_nm, config_.sequence_step_ms, config_.bandwidth)));
  MVHSI_RETURN_IF_ERROR(check(protocol_.setOutputMode(KuriosOutputMode::SequenceExternal)));
  std::lock_guard lock(state_mutex_);
  sequence_armed_ = true;
  commanded_nm_ = wavelengths_nm.front();
  settled_at_ = clock_.now() + fromMs(config_.settle_ms);
  return OkStatus();
}

Status KuriosTunableFilter::disarmSequence() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(check(protocol_.setOutputMode(KuriosOutputMode::Manual)));
  auto nm = protocol_.wavelength();
  MVHSI_RETURN_IF_ERROR(check(nm.status()));
  std::lock_guard lock(state_mutex_);
  sequence_armed_ = false;
  commanded_nm_ = *nm;
  return OkStatus();
}

void KuriosTunableFilter::registerProperties() {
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
  p.add({.name = "bandwidth",
         .type = PropertyType::String,
         .description = "bandwidth mode (BW=); black blocks the beam",
         .allowed_values = {"wide", "medium", "narrow", "black"}},
        cached([this] { return std::string(toString(config_.bandwidth)); }), [this](const PropertyValue& v) {
          const std::string& name = std::get<std::string>(v);
          for (KuriosBandwidth b : {KuriosBandwidth::Wide, KuriosBandwidth::Medium, KuriosBandwidth::Narrow,
                                    KuriosBandwidth::Black})
            if (toString(b) == name) return setBandwidth(b);
          return errorf(Code::kInvalidArgument, "unknown bandwidth mode '{}'", name);
        });
  p.add({.name = "min_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = "shortest wavelength (SP?)",
         .read_only = true},
        cached([this] { return range_.min_nm; }));
  p.add({.name = "max_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = "longest wavelength (SP?)",
         .read_only = true},
        cached([this] { return range_.max_nm; }));
  p.add({.name = "fwhm_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = "passband FWHM of the configured bandwidth mode",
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
  p.add({.name = "temperature_c",
         .type = PropertyType::Double,
         .unit = "degC",
         .description = "filter temperature at open (TP?)",
         .read_only = true},
        cached([this] { return temperature_c_; }));
  p.add({.name = "sequence_armed",
         .type = PropertyType::Bool,
         .description = "stepping through the sequence on external triggers",
         .read_only = true},
        cached([this] { return sequence_armed_; }));
  p.add({.name = "device_serial",
         .type = PropertyType::String,
         .description = "optical head serial (*idn?)",
         .read_only = true},
        cached([this] { return serial_; }));
  p.add({.name = "firmware",
         .type = PropertyType::String,
         .description = "firmware version (*idn?)",
         .read_only = true},
        cached([this] { return firmware_; }));
  p.add({.name = "identity",
         .type = PropertyType::String,
         .description = "the controller's *idn? answer",
         .read_only = true},
        cached([this] { return identity_; }));
  transport::addSerialProperties(p, session_.endpoint(), session_.status());
}

}  // namespace mvhsi::drivers
