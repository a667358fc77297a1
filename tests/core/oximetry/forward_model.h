// SPDX-License-Identifier: Apache-2.0
// The oximetry tests' forward model (docs/oximetry.md), independent of the code under test: on a fine
// wavelength grid
//   A(λ) = cL·[S·ε_HbO2(λ) + (1 − S)·ε_Hb(λ)] + a + b·(λ − 560) + m·(λ/560)^−3.46,   R(λ) = 10^−A(λ),
// and each band sees R_k = Σ g_k(λ)·R(λ) with a normalised Gaussian passband g_k (FWHM 0 = a delta at the
// centre).
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "core/spectral/extinction.h"

namespace mvhsi::testing {

struct TissueSample {
  double sto2 = 0.5;     // fraction
  double cl = 1e-5;      // concentration × path length, M·cm
  double a = 0.3;        // baseline offset, OD
  double b = 0.0;        // baseline slope, OD/nm
  double melanin = 0.0;  // OD of a λ^−3.46 term at 560 nm
};

class ForwardModel {
 public:
  ForwardModel(const std::vector<double>& wavelengths_nm, const std::vector<double>& fwhm_nm,
               const spectral::ExtinctionTable& table, double step_nm = 0.25) {
    for (size_t k = 0; k < wavelengths_nm.size(); ++k) {
      Band band;
      const double c = wavelengths_nm[k], f = fwhm_nm[k];
      if (f <= 0.0) {
        band.nm = {c};
        band.w = {1.0};
      } else {
        const double sigma = f / (2.0 * std::sqrt(2.0 * std::log(2.0)));
        double sum = 0.0;
        for (double nm = c - 3.0 * f; nm <= c + 3.0 * f + 1e-9; nm += step_nm) {
          band.nm.push_back(nm);
          band.w.push_back(std::exp(-0.5 * std::pow((nm - c) / sigma, 2.0)));
          sum += band.w.back();
        }
        for (double& w : band.w) w /= sum;
      }
      for (double nm : band.nm) {
        band.e_hbo2.push_back(table.hbo2(nm));
        band.e_hb.push_back(table.hb(nm));
      }
      bands_.push_back(std::move(band));
    }
  }

  std::vector<double> reflectance(const TissueSample& s) const {
    std::vector<double> r;
    for (const Band& band : bands_) {
      double sum = 0.0;
      for (size_t i = 0; i < band.nm.size(); ++i) {
        const double nm = band.nm[i];
        const double A = s.cl * (s.sto2 * band.e_hbo2[i] + (1.0 - s.sto2) * band.e_hb[i]) + s.a +
                         s.b * (nm - 560.0) + s.melanin * std::pow(nm / 560.0, -3.46);
        sum += band.w[i] * std::pow(10.0, -A);
      }
      r.push_back(sum);
    }
    return r;
  }

 private:
  struct Band {
    std::vector<double> nm, w, e_hbo2, e_hb;
  };
  std::vector<Band> bands_;
};

// The notes' parameter distribution: cL ~ U(0.5, 1.5)e−5 M·cm, a ~ U(0.1, 0.5), b ~ U(−4e−3, 4e−3)/nm.
inline TissueSample drawSample(std::mt19937_64& rng, double sto2) {
  std::uniform_real_distribution<double> cl(0.5e-5, 1.5e-5), a(0.1, 0.5), b(-4e-3, 4e-3);
  TissueSample s;
  s.sto2 = sto2;
  s.cl = cl(rng);
  s.a = a(rng);
  s.b = b(rng);
  return s;
}

}  // namespace mvhsi::testing
