// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/varispec_tunable_filter.h"

namespace mvhsi::drivers {

using Code = absl::StatusCode;
using transport::OpenPhase;

namespace {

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
      state_(core(), clock, config_.range, config_.settle_ms, config_.peak_transmission) {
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
  state_.opened({.min_nm = version.min_nm,
                 .max_nm = version.max_nm,
                 .serial = version.serial,
                 .firmware = version.firmware,
                 .wavelength_nm = nm.value_or((version.min_nm + version.max_nm) / 2)});
  setIdentity("", version.serial, version.firmware);
  return OkStatus();
}

// Nothing to make safe on a filter: the line is simply let go.
void VarispecTunableFilter::doClose() noexcept { session_.close(); }

FilterRange VarispecTunableFilter::range() const { return state_.range(); }

Status VarispecTunableFilter::setWavelength(double nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(state_.checkRange(nm));
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(state_.refuseWhileArmed("TTL Sync"));
  MVHSI_RETURN_IF_ERROR(check(protocol_.tune(nm)));
  state_.tuned(nm);
  return OkStatus();
}

StatusOr<double> VarispecTunableFilter::wavelength() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (auto nm = state_.commandedUnlessArmed()) return *nm;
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
  return *busy || state_.settling();
}

std::chrono::nanoseconds VarispecTunableFilter::typicalSettle() const { return state_.typicalSettle(); }

Status VarispecTunableFilter::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const Clock::TimePoint deadline = clock_.now() + timeout;
  const std::string too_long =
      fmt::format("still tuning after {:.0f} ms", std::chrono::duration<double, std::milli>(timeout).count());
  {
    std::lock_guard io(session_.io());
    MVHSI_RETURN_IF_ERROR(requireOpen());
    MVHSI_RETURN_IF_ERROR(check(protocol_.waitIdle(deadline, config_.timing.busy_poll, cancel, too_long)));
    // A command that waited behind a busy filter shows its error only now.
    MVHSI_RETURN_IF_ERROR(check(protocol_.checkError("tuning")));
  }
  // The liquid crystals settle after the controller is done: the configured settle time, no device signal.
  return state_.waitSettled(deadline, timeout, cancel);
}

Passband VarispecTunableFilter::passband(double nm) const { return state_.passband(nm); }

Status VarispecTunableFilter::armSequence(const std::vector<double>& wavelengths_nm) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(state_.checkSequence(wavelengths_nm, 128, "a palette", "bands"));
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(check(protocol_.loadPalette(wavelengths_nm)));
  MVHSI_RETURN_IF_ERROR(check(protocol_.armPaletteSync()));
  state_.tuned(wavelengths_nm.front(), /*armed=*/true);
  return OkStatus();
}

Status VarispecTunableFilter::disarmSequence() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(check(protocol_.disarmSync()));
  auto nm = protocol_.wavelength();
  MVHSI_RETURN_IF_ERROR(check(nm.status()));
  state_.disarmed(*nm);
  return OkStatus();
}

void VarispecTunableFilter::registerProperties() {
  PropertySet& p = properties();
  state_.addProperties(p, [this](double nm) { return setWavelength(nm); },
                       {.range_query = "V?",
                        .identity_query = "V?",
                        .serial_what = "serial number",
                        .fwhm_what = "passband FWHM",
                        .sequence_what = "stepping through the palette on TTL Sync pulses"});
  transport::addSerialProperties(p, session_.endpoint(), session_.status());
}

}  // namespace mvhsi::drivers
