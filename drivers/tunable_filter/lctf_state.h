// SPDX-License-Identifier: Apache-2.0
// What a serial LCTF backend (VariSpec, Kurios) knows without asking its controller: the range, the last
// commanded wavelength and when the crystals will have settled, whether a triggered sequence is armed, and
// the identity read at open. Neither controller reports settling, so settling is the configured settle time
// after each change. Thread-safe: getters and properties read it while a command runs on the serial line.
#pragma once

#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "drivers/common/device_base.h"
#include "drivers/tunable_filter/tunable_filter.h"

namespace mvhsi::drivers {

// What the controller said at open.
struct LctfOpened {
  double min_nm = 0, max_nm = 0;
  std::string serial, firmware;
  double wavelength_nm = 0;
};

// The words of the shared properties' descriptions that differ between controllers.
struct LctfPropertyWords {
  std::string range_query;     // "V?", "SP?"
  std::string identity_query;  // "V?", "*idn?"
  std::string serial_what;     // "serial number", "optical head serial"
  std::string fwhm_what;       // "passband FWHM"
  std::string sequence_what;   // "stepping through the palette on TTL Sync pulses"
};

class LctfState {
 public:
  LctfState(const DeviceCore& core, Clock& clock, FilterRange range, double settle_ms,
            double peak_transmission);

  void opened(const LctfOpened& o);

  FilterRange range() const;
  // OutOfRange naming the range when `nm` is outside it.
  Status checkRange(double nm) const;
  // InvalidArgument unless 1..max_steps wavelengths ("a palette holds 1 to 128 bands"), each in range.
  Status checkSequence(const std::vector<double>& nm, size_t max_steps, std::string_view holder,
                       std::string_view steps) const;
  // FailedPrecondition while a triggered sequence is armed: `how` names it ("TTL Sync").
  Status refuseWhileArmed(std::string_view how) const;
  bool armed() const;
  // The commanded wavelength, unless a sequence steps on its own (then only the controller knows).
  std::optional<double> commandedUnlessArmed() const;

  // A wavelength was commanded (`armed`: by arming a sequence at its first band); settling starts now.
  void tuned(double nm, bool armed = false);
  // The sequence is disarmed; the controller is at `nm` when it said so.
  void disarmed(std::optional<double> nm);

  // Within the settle time of the last change.
  bool settling() const;
  std::chrono::nanoseconds typicalSettle() const;
  // Sleeps until the last change has settled; DeadlineExceeded (after sleeping to `deadline`) when that is
  // later than `deadline`, Aborted when cancelled.
  Status waitSettled(Clock::TimePoint deadline, std::chrono::nanoseconds timeout,
                     std::stop_token cancel) const;
  Passband passband(double nm) const;

  // wavelength_nm (written through `tune`), min_nm, max_nm, fwhm_nm, settle_ms, settling, sequence_armed,
  // device_serial and firmware.
  void addProperties(PropertySet& p, std::function<Status(double)> tune, const LctfPropertyWords& words);

 private:
  const DeviceCore& core_;
  Clock& clock_;
  const double peak_transmission_;
  mutable std::mutex mutex_;
  FilterRange range_;
  double settle_ms_;
  double commanded_nm_;
  bool armed_ = false;
  std::string serial_, firmware_;
  Clock::TimePoint settled_at_{};
};

}  // namespace mvhsi::drivers
