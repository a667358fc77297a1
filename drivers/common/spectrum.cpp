// SPDX-License-Identifier: Apache-2.0
#include "drivers/common/spectrum.h"

#include <cmath>

namespace mvhsi::drivers {

double Spectrum::at(double nm) const {
  if (values.empty() || step_nm <= 0) return 0.0;
  const double x = (nm - start_nm) / step_nm;
  if (x < 0 || x > double(values.size() - 1)) return 0.0;
  const size_t i = static_cast<size_t>(std::floor(x));
  if (i + 1 >= values.size()) return values.back();
  const double f = x - double(i);
  return values[i] * (1 - f) + values[i + 1] * f;
}

Spectrum darkSpectrum(double min_nm, double max_nm) {
  return Spectrum{.start_nm = min_nm, .step_nm = max_nm - min_nm, .values = {0.0, 0.0}};
}

double Passband::transmission(double nm) const {
  if (fwhm_nm <= 0) return nm == centre_nm ? peak_transmission : 0.0;
  // Gaussian with the given full width at half maximum: exp(-4 ln2 (x/FWHM)^2).
  const double d = (nm - centre_nm) / fwhm_nm;
  return peak_transmission * std::exp(-4.0 * std::log(2.0) * d * d);
}

}  // namespace mvhsi::drivers
