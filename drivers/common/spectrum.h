// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <vector>

namespace mvhsi::drivers {

// A sampled spectrum on a uniform wavelength grid: value i is at start_nm + i*step_nm.
// Light sources use it for relative spectral power (0..1 of the source's maximum).
struct Spectrum {
  double start_nm = 380.0;
  double step_nm = 1.0;
  std::vector<double> values;

  double endNm() const { return values.empty() ? start_nm : start_nm + step_nm * double(values.size() - 1); }
  // Linear interpolation; 0 outside the grid.
  double at(double nm) const;
  bool empty() const { return values.empty(); }
};

// No light over [min_nm, max_nm]: what a light source that is off emits.
Spectrum darkSpectrum(double min_nm, double max_nm);

// A filter's transmission around its tuned wavelength: Gaussian with this FWHM, scaled to peak_transmission.
// Enough for the LCTF (paper: 7 nm bandwidth); a measured curve can replace it later without API change.
struct Passband {
  double centre_nm = 0.0;
  double fwhm_nm = 7.0;
  double peak_transmission = 1.0;

  double transmission(double nm) const;
};

}  // namespace mvhsi::drivers
