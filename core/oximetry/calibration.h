// SPDX-License-Identifier: Apache-2.0
// StO2 calibration curve from a diffuse-reflectance forward model (the approach of the paper's ref. 12, Huang et
// al. 2015, and of Myers et al. 2005): the linear fit assumes Beer–Lambert with a wavelength-independent path
// length, but in a scattering medium the path length shrinks where absorption is strong, which compresses the
// estimate (diffusion theory: true 99 % reads ≈ 75 %, true 0 % reads ≈ 10 %). The compression depends on the
// true StO2 and hardly on haemoglobin content or scattering (±1–2 pp over THb 20–150 µM, µs′ 10–40 /cm), so a
// single monotone curve per band set and method maps the estimate back.
//
// Forward model: total diffuse reflectance of a semi-infinite medium (Farrell, Patterson & Wilson, Med. Phys.
// 19:879, 1992, with the internal-reflection parameter of Groenhuis et al. 1983), µa = ln10·tHb·[S·ε_HbO2 +
// (1−S)·ε_Hb] + µa_background, µs′ = µs′(500 nm)·(λ/500)^−b, integrated over each band's Gaussian passband and
// fitted by the same OximetryModel. The curve is the median over a grid of nuisance parameters.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/base/status.h"
#include "core/oximetry/oximetry.h"
#include "core/spectral/extinction.h"

namespace mvhsi::oximetry {

// Nuisance parameters the curve is averaged over (typical skin and blood phantoms).
struct DiffusionPrior {
  std::vector<double> thb_uM = {20, 50, 100, 150};      // haemoglobin (tetramer-equivalent ε), µM
  std::vector<double> musp_500_per_cm = {10, 20, 40};   // reduced scattering at 500 nm, 1/cm
  std::vector<double> scatter_power = {0.7, 1.0, 1.3};  // µs′ ∝ λ^−b
  std::vector<double> background_mua_per_cm = {0.0, 0.2};
  double refractive_index = 1.4;
};

// Total diffuse reflectance (Farrell et al. 1992) for µa, µs′ in 1/cm and the tissue refractive index.
double diffuseReflectance(double mua_per_cm, double musp_per_cm, double refractive_index);

class Sto2Calibration {
 public:
  // No correction (the plain Beer–Lambert estimate).
  static Sto2Calibration none();
  // The diffusion-theory curve for `model`'s bands, passbands and method. Internal error if the simulated
  // estimates are not monotone in the true StO2 (a band set that cannot rank saturations).
  static StatusOr<Sto2Calibration> diffusion(const OximetryModel& model, const spectral::ExtinctionTable& table,
                                             const DiffusionPrior& prior = {});

  bool enabled() const { return !estimate_.empty(); }
  std::string name() const { return enabled() ? "diffusion" : "none"; }
  // True StO2 (fraction) for an estimate; estimates below the curve's start map to 0, above its end to 1.
  // NaN stays NaN.
  double apply(double estimate) const;
  void applyInPlace(cv::Mat& sto2) const;  // CV_32F map

  // The curve: estimate (median over the prior) at true StO2 = 0, 0.01, …, 1, and the largest spread
  // (max − min over the prior, pp) at any point: the curve's own uncertainty.
  const std::vector<double>& estimates() const { return estimate_; }
  double spreadPp() const { return spread_pp_; }

 private:
  std::vector<double> estimate_;  // monotone non-decreasing, index k ↔ true StO2 k/100
  double spread_pp_ = 0.0;
};

}  // namespace mvhsi::oximetry
