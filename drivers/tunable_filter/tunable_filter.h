// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <stop_token>

#include "drivers/common/device.h"
#include "drivers/common/spectrum.h"

namespace mvhsi::drivers {

struct FilterRange {
  double min_nm = 400.0;  // VariSpec VIS: 400–720 nm
  double max_nm = 720.0;
  double fwhm_nm = 7.0;  // bandwidth of the passband
};

// A liquid-crystal tunable filter in front of the spectral camera's lens (paper: CRi VariSpec).
class TunableFilter : public Device {
 public:
  virtual FilterRange range() const = 0;

  // Starts tuning to `nm` and returns once the command is accepted; the filter is busy until settled.
  // OutOfRange outside range(), Unavailable if the controller does not answer.
  virtual Status setWavelength(double nm) = 0;
  // The wavelength last requested (the filter may still be settling towards it).
  virtual StatusOr<double> wavelength() = 0;
  virtual StatusOr<bool> busy() = 0;
  // Typical settle time after a wavelength change (VariSpec: ~50 ms VIS, up to 150 ms).
  virtual std::chrono::nanoseconds typicalSettle() const = 0;
  // Blocks until not busy: DeadlineExceeded after `timeout`, Aborted on `cancel`.
  virtual Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) = 0;

  // Transmission when tuned to `nm` (for processing: band-averaged extinction, and for the simulator).
  virtual Passband passband(double nm) const = 0;

  // Whether the filter sits on a slide that takes it out of the spectral camera's path (OL490 mode needs it
  // out). Without one (the default) mounting it is the operator's job and setInPath() is FailedPrecondition.
  virtual bool hasSlide() const { return false; }
  virtual Status setInPath(bool in_path);
  // Whether the filter is in the camera's path; a filter without a slide always is.
  virtual bool inPath() const { return true; }
};

}  // namespace mvhsi::drivers
