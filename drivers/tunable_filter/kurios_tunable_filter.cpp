// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/kurios_tunable_filter.h"

namespace mvhsi::drivers {

using Code = absl::StatusCode;
using transport::OpenPhase;

namespace {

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
      state_(core(), clock, config_.range, config_.settle_ms, config_.peak_transmission),
      bandwidth_(config_.bandwidth) {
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
  KuriosBandwidth bandwidth;
  {
    std::lock_guard lock(extra_mutex_);
    bandwidth = bandwidth_;
  }
  MVHSI_RETURN_IF_ERROR(protocol_.setBandwidth(bandwidth));
  MVHSI_ASSIGN_OR_RETURN(double nm, protocol_.wavelength());
  MVHSI_ASSIGN_OR_RETURN(double temperature, protocol_.temperature());
  state_.opened({.min_nm = limits.first,
                 .max_nm = limits.second,
                 .serial = id.head_serial,
                 .firmware = id.firmware,
                 .wavelength_nm = nm});
  setIdentity("", id.head_serial, id.firmware);
  std::lock_guard lock(extra_mutex_);
  identity_ = id.text;
  temperature_c_ = temperature;
  return OkStatus();
}

void KuriosTunableFilter::doClose() noexcept { session_.close(); }

FilterRange KuriosTunableFilter::range() const { return state_.range(); }

Status KuriosTunableFilter::setWavelength(double nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(state_.checkRange(nm));
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(state_.refuseWhileArmed("output mode 3"));
  MVHSI_RETURN_IF_ERROR(check(protocol_.tune(nm)));
  state_.tuned(nm);
  return OkStatus();
}

StatusOr<double> KuriosTunableFilter::wavelength() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (auto nm = state_.commandedUnlessArmed()) return *nm;
  std::lock_guard io(session_.io());
  auto nm = protocol_.wavelength();
  MVHSI_RETURN_IF_ERROR(check(nm.status()));
  return *nm;
}

StatusOr<bool> KuriosTunableFilter::busy() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  return state_.settling();
}

std::chrono::nanoseconds KuriosTunableFilter::typicalSettle() const { return state_.typicalSettle(); }

Status KuriosTunableFilter::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  return state_.waitSettled(clock_.now() + timeout, timeout, cancel);
}

Passband KuriosTunableFilter::passband(double nm) const { return state_.passband(nm); }

Status KuriosTunableFilter::setBandwidth(KuriosBandwidth bandwidth) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(check(protocol_.setBandwidth(bandwidth)));
  std::lock_guard lock(extra_mutex_);
  bandwidth_ = bandwidth;
  return OkStatus();
}

Status KuriosTunableFilter::armSequence(const std::vector<double>& wavelengths_nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(state_.checkSequence(wavelengths_nm, 1024, "a sequence", "steps"));
  KuriosBandwidth bandwidth;
  {
    std::lock_guard lock(extra_mutex_);
    bandwidth = bandwidth_;
  }
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(check(protocol_.setOutputMode(KuriosOutputMode::Manual)));
  MVHSI_RETURN_IF_ERROR(check(protocol_.loadSequence(wavelengths_nm, config_.sequence_step_ms, bandwidth)));
  MVHSI_RETURN_IF_ERROR(check(protocol_.setOutputMode(KuriosOutputMode::SequenceExternal)));
  state_.tuned(wavelengths_nm.front(), /*armed=*/true);
  return OkStatus();
}

Status KuriosTunableFilter::disarmSequence() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(check(protocol_.setOutputMode(KuriosOutputMode::Manual)));
  auto nm = protocol_.wavelength();
  MVHSI_RETURN_IF_ERROR(check(nm.status()));
  state_.disarmed(*nm);
  return OkStatus();
}

void KuriosTunableFilter::registerProperties() {
  PropertySet& p = properties();
  state_.addProperties(p, [this](double nm) { return setWavelength(nm); },
                       {.range_query = "SP?",
                        .identity_query = "*idn?",
                        .serial_what = "optical head serial",
                        .fwhm_what = "passband FWHM of the configured bandwidth mode",
                        .sequence_what = "stepping through the sequence on external triggers"});
  auto cached = [this](auto read) {
    return [this, read] {
      std::lock_guard lock(extra_mutex_);
      return PropertyValue(read());
    };
  };
  p.add({.name = "bandwidth",
         .type = PropertyType::String,
         .description = "bandwidth mode (BW=); black blocks the beam",
         .allowed_values = {"wide", "medium", "narrow", "black"}},
        cached([this] { return std::string(toString(bandwidth_)); }), [this](const PropertyValue& v) {
          const std::string& name = std::get<std::string>(v);
          for (KuriosBandwidth b : {KuriosBandwidth::Wide, KuriosBandwidth::Medium, KuriosBandwidth::Narrow,
                                    KuriosBandwidth::Black})
            if (toString(b) == name) return setBandwidth(b);
          return errorf(Code::kInvalidArgument, "unknown bandwidth mode '{}'", name);
        });
  p.add({.name = "temperature_c",
         .type = PropertyType::Double,
         .unit = "degC",
         .description = "filter temperature at open (TP?)",
         .read_only = true},
        cached([this] { return temperature_c_; }));
  p.add({.name = "identity",
         .type = PropertyType::String,
         .description = "the controller's *idn? answer",
         .read_only = true},
        cached([this] { return identity_; }));
  transport::addSerialProperties(p, session_.endpoint(), session_.status());
}

}  // namespace mvhsi::drivers
