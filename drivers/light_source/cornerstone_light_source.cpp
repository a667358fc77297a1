// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/cornerstone_light_source.h"

#include <algorithm>
#include <cmath>

namespace mvhsi::drivers {

using Code = absl::StatusCode;

namespace {

Clock::Duration fromMs(double ms) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double, std::milli>(ms));
}

double toMs(Clock::Duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// The band leaving the exit slit, modelled as a Gaussian of the slits' FWHM on a 0.5 nm grid (±3 FWHM,
// clipped to the range).
Spectrum band(double centre_nm, double fwhm_nm, double lo_nm, double hi_nm) {
  const Passband shape{.centre_nm = centre_nm, .fwhm_nm = fwhm_nm, .peak_transmission = 1.0};
  Spectrum s;
  s.step_nm = 0.5;
  s.start_nm = std::max(lo_nm, std::floor((centre_nm - 3 * fwhm_nm) * 2) / 2);
  const double end = std::min(hi_nm, centre_nm + 3 * fwhm_nm);
  for (double nm = s.start_nm; nm <= end + 1e-9; nm += s.step_nm) s.values.push_back(shape.transmission(nm));
  return s;
}

DeviceInfo infoFor(const CornerstoneConfig& c) {
  return DeviceInfo{.id = c.id,
                    .kind = DeviceKind::LightSource,
                    .backend = "cornerstone",
                    .model = c.model,
                    .serial = "",
                    .firmware = ""};
}

}  // namespace

CornerstoneLightSource::CornerstoneLightSource(CornerstoneConfig config, Clock& clock,
                                               transport::SerialPortOpener opener)
    : DeviceBase(infoFor(config)),
      config_(std::move(config)),
      clock_(clock),
      session_(clock, config_.endpoint, std::move(opener), who(), [this](DeviceState s) { setState(s); }),
      protocol_(session_.link(), clock, who(), config_.timing, config_.crlf),
      centre_nm_((config_.range.min_nm + config_.range.max_nm) / 2) {
  registerProperties();
}

CornerstoneLightSource::~CornerstoneLightSource() { close(); }

Status CornerstoneLightSource::doOpen(std::stop_token cancel) {
  return session_.open(cancel, [this](std::stop_token c) { return start(c); });
}

Status CornerstoneLightSource::start(std::stop_token cancel) {
  MVHSI_ASSIGN_OR_RETURN(std::string identity,
                         protocol_.synchronise(clock_.now() + config_.timing.move_timeout, cancel));
  // Safe state first: the lamp's light stays in the monochromator.
  MVHSI_RETURN_IF_ERROR(protocol_.command("SHUTTER C"));
  if (config_.grating > 0) {
    MVHSI_RETURN_IF_ERROR(protocol_.start(fmt::format("GRAT {}", config_.grating)));
    MVHSI_RETURN_IF_ERROR(protocol_.finish(clock_.now() + config_.timing.move_timeout, cancel));
  }
  MVHSI_ASSIGN_OR_RETURN(double nm, protocol_.wavelength());
  std::lock_guard lock(state_mutex_);
  identity_ = identity;
  centre_nm_ = nm;
  zero_order_ = false;
  on_ = false;
  moving_ = false;
  settled_at_ = clock_.now() + fromMs(config_.shutter_ms);
  return OkStatus();
}

void CornerstoneLightSource::doClose() noexcept {
  // Light off before letting go: bounded on a dead or busy line (the echo is waited for, not the status).
  session_.close([this] { protocol_.sendBestEffort("SHUTTER C"); });
  std::lock_guard lock(state_mutex_);
  on_ = false;
  moving_ = false;
}

Status CornerstoneLightSource::finishMove(Clock::TimePoint deadline, std::stop_token cancel) {
  if (!protocol_.pending()) return OkStatus();
  Clock::TimePoint move_deadline;
  {
    std::lock_guard lock(state_mutex_);
    move_deadline = move_deadline_;
  }
  Status st = protocol_.finish(std::min(deadline, move_deadline), cancel);
  // The caller's timeout, not the move's: the move stays pending.
  if (st.code() == Code::kDeadlineExceeded && deadline < move_deadline)
    return error(Code::kDeadlineExceeded, "grating still moving");
  if (st.code() == Code::kAborted) return st;
  // Past move_timeout_s the monochromator's state is unknown: reopen to resynchronise.
  if (st.code() == Code::kDeadlineExceeded) setState(DeviceState::Error);
  {
    std::lock_guard lock(state_mutex_);
    moving_ = false;
    settled_at_ = std::max(settled_at_, clock_.now() + fromMs(config_.move_settle_ms));
  }
  if (!st.ok() && st.code() != Code::kUnavailable && st.code() != Code::kDeadlineExceeded) {
    // A refused move leaves the grating where it was: learn where.
    auto nm = protocol_.wavelength();
    if (nm.ok()) {
      std::lock_guard lock(state_mutex_);
      centre_nm_ = *nm;
    }
  }
  return check(st);
}

Status CornerstoneLightSource::startMove(double nm, bool zero_order) {
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  // One move at a time: a move still running is waited for (within its own timeout).
  MVHSI_RETURN_IF_ERROR(finishMove(Clock::TimePoint::max(), {}));
  MVHSI_RETURN_IF_ERROR(check(protocol_.start(fmt::format("GOWAVE {:.3f}", nm))));
  std::lock_guard lock(state_mutex_);
  centre_nm_ = nm;
  zero_order_ = zero_order;
  moving_ = true;
  move_deadline_ = clock_.now() + config_.timing.move_timeout;
  return OkStatus();
}

Status CornerstoneLightSource::setBand(double centre_nm, double bandwidth_nm, double intensity) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const LightSourceRange& r = config_.range;
  if (!(centre_nm >= r.min_nm && centre_nm <= r.max_nm))
    return errorf(Code::kOutOfRange,
                  "band centre {} nm outside [{}, {}] nm (the grating's range in the "
                  "config)",
                  centre_nm, r.min_nm, r.max_nm);
  if (!(std::abs(bandwidth_nm - r.resolution_nm) <= 0.05 * r.resolution_nm))
    return errorf(Code::kInvalidArgument,
                  "a {} nm band was asked for, but the slits give {} nm (bandwidth_nm): change the slits "
                  "and the config, or ask for {} nm",
                  bandwidth_nm, r.resolution_nm, r.resolution_nm);
  if (std::abs(intensity - 1.0) > 1e-9)
    return errorf(Code::kInvalidArgument,
                  "intensity {} asked for, but a monochromator has no attenuator (1 only; setOutput "
                  "closes the shutter)",
                  intensity);
  return startMove(centre_nm, false);
}

Status CornerstoneLightSource::setSpectrum(const Spectrum& spectrum) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  if (!config_.zero_order_white)
    return error(Code::kFailedPrecondition,
                 "a monochromator emits one band (setBand); white light needs zero order, which is off "
                 "(set zero_order_white after checking GOWAVE 0 on the bench) — or use the lamp role");
  if (spectrum.empty() || spectrum.step_nm <= 0)
    return error(Code::kInvalidArgument, "empty spectrum or non-positive step");
  for (double v : spectrum.values)
    if (!(v >= 0.0 && v <= 1.0))
      return errorf(Code::kOutOfRange, "spectrum value {} outside [0, 1] (relative power)", v);
  // Zero order passes the lamp's whole spectrum: the shape cannot be chosen, only white light.
  return startMove(0.0, true);
}

Status CornerstoneLightSource::setOutput(bool on) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard io(session_.io());
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_RETURN_IF_ERROR(finishMove(Clock::TimePoint::max(), {}));
  MVHSI_RETURN_IF_ERROR(check(protocol_.command(on ? "SHUTTER O" : "SHUTTER C")));
  std::lock_guard lock(state_mutex_);
  on_ = on;
  settled_at_ = std::max(settled_at_, clock_.now() + fromMs(config_.shutter_ms));
  return OkStatus();
}

StatusOr<bool> CornerstoneLightSource::outputOn() {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(state_mutex_);
  return on_;
}

std::chrono::nanoseconds CornerstoneLightSource::switchingTime() const {
  return fromMs(config_.typical_move_ms + config_.move_settle_ms);
}

Status CornerstoneLightSource::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  const Clock::TimePoint deadline = clock_.now() + timeout;
  {
    std::lock_guard io(session_.io());
    MVHSI_RETURN_IF_ERROR(requireOpen());
    Status st = finishMove(deadline, cancel);
    if (st.code() == Code::kDeadlineExceeded && state() == DeviceState::Ready)
      return errorf(Code::kDeadlineExceeded, "grating still moving after {:.0f} ms", toMs(timeout));
    MVHSI_RETURN_IF_ERROR(st);
  }
  Clock::TimePoint settled;
  {
    std::lock_guard lock(state_mutex_);
    settled = settled_at_;
  }
  if (settled > deadline) {
    if (!clock_.sleepUntil(deadline, cancel)) return error(Code::kAborted, "settling cancelled");
    return errorf(Code::kDeadlineExceeded, "shutter or grating still settling after {:.0f} ms",
                  toMs(timeout));
  }
  if (settled > clock_.now() && !clock_.sleepUntil(settled, cancel))
    return error(Code::kAborted, "settling cancelled");
  return OkStatus();
}

Spectrum CornerstoneLightSource::emittedSpectrum() const {
  std::lock_guard lock(state_mutex_);
  const LightSourceRange& r = config_.range;
  Spectrum s;
  s.start_nm = r.min_nm;
  s.step_nm = r.max_nm - r.min_nm;
  s.values = {0.0, 0.0};
  if (!on_) return s;
  if (zero_order_) {
    s.values = {1.0, 1.0};  // the lamp's spectrum, not measured here: flat as a stand-in
    return s;
  }
  return band(centre_nm_, r.resolution_nm, r.min_nm, r.max_nm);
}

void CornerstoneLightSource::registerProperties() {
  PropertySet& p = properties();
  const LightSourceRange& r = config_.range;
  auto cached = [this](auto read) {
    return [this, read] {
      std::lock_guard lock(state_mutex_);
      return PropertyValue(read());
    };
  };
  p.add({.name = "output_on", .type = PropertyType::Bool, .description = "shutter open"},
        cached([this] { return on_; }),
        [this](const PropertyValue& v) { return setOutput(std::get<bool>(v)); });
  p.add({.name = "centre_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = "wavelength the grating is set to (last commanded)",
         .min = r.min_nm,
         .max = r.max_nm},
        cached([this] { return centre_nm_; }),
        [this](const PropertyValue& v) { return setBand(std::get<double>(v), config_.range.resolution_nm); });
  p.add({.name = "bandwidth_nm",
         .type = PropertyType::Double,
         .unit = "nm",
         .description = "band FWHM, set by the slits",
         .read_only = true},
        [bw = r.resolution_nm] { return PropertyValue(bw); });
  p.add({.name = "moving",
         .type = PropertyType::Bool,
         .description = "a grating move has not reported yet",
         .read_only = true},
        cached([this] { return moving_; }));
  p.add({.name = "zero_order",
         .type = PropertyType::Bool,
         .description = "at zero order (white light)",
         .read_only = true},
        cached([this] { return zero_order_; }));
  p.add({.name = "identity",
         .type = PropertyType::String,
         .description = "the monochromator's INFO? answer",
         .read_only = true},
        cached([this] { return identity_; }));
  transport::addSerialProperties(p, session_.endpoint(), session_.status());
}

}  // namespace mvhsi::drivers
