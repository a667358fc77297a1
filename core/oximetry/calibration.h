// SPDX-License-Identifier: Apache-2.0
// StO2 calibration curve from a diffuse-reflectance forward model (the approach of the paper's ref. 12, Huang
// et al. 2015, and of Myers et al. 2005): the linear fit assumes Beer–Lambert with a wavelength-independent
// path length, but in a scattering medium the path length shrinks where absorption is strong, which
// compresses the estimate (diffusion theory: true 99 % reads ≈ 75 %, true 0 % reads ≈ 10 %). The compression
// depends on the true StO2 and hardly on haemoglobin content or scattering (±1–2 pp over THb 20–150 µM, µs′
// 10–40 /cm), so a single monotone curve per band set and method maps the estimate back.
//
// Forward model: total diffuse reflectance of a semi-infinite medium in the δ-P1 approximation of radiative
// transport (Carp et al. 2004; Farrell's diffusion theory, 1992, selectable for comparison), with the
// internal-reflection parameter of Groenhuis et al. 1983, µa = ln10·tHb·[S·ε_HbO2 + (1−S)·ε_Hb] +
// µa_background, µs′ = µs′(500 nm)·(λ/500)^−b, integrated over each band's Gaussian passband and fitted by
// the same OximetryModel. The curve is the median over a grid of nuisance parameters.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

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
  // Which approximation of the transport equation gives R(µa, µs′): δ-P1 by default (see deltaP1Reflectance);
  // Farrell's point-source diffusion theory is kept for comparison.
  enum class Approximation { kFarrellDiffusion, kDeltaP1 };
  Approximation approximation = Approximation::kDeltaP1;
  double anisotropy_g = 0.9;  // δ-P1 only: Henyey–Greenstein g of soft tissue (Jacques 2013: 0.8–0.95)
  // Total diffuse reflectance of the chosen approximation at this prior's refractive index (and g).
  double reflectance(double mua_per_cm, double musp_per_cm) const;
  // A wider prior for the conditioned curve (`conditioned`): thin to thick blood content, phantom-like to
  // skin-like scattering (Jacques 2013, Phys. Med. Biol. 58:R37: skin µs′(500) ≈ 46 cm⁻¹, b ≈ 1.4; soft
  // tissues 10–60 cm⁻¹, b 0.7–1.6), a constant background. 7·6·4·2 = 336 combinations.
  static DiffusionPrior wide();
};

// The boundary's internal-reflection parameter A = (1 + r_id)/(1 − r_id) for tissue of refractive index n
// against air, r_id = −1.440/n² + 0.710/n + 0.668 + 0.0636·n (Groenhuis et al. 1983); both models below use
// it.
double internalReflectionA(double refractive_index);
// Total diffuse reflectance (Farrell et al. 1992) for µa, µs′ in 1/cm and the tissue refractive index.
double diffuseReflectance(double mua_per_cm, double musp_per_cm, double refractive_index);
// Total diffuse reflectance in the δ-P1 approximation (Carp, Prahl & Venugopalan, J. Biomed. Opt. 9:632,
// 2004): a broad collimated beam on a semi-infinite medium whose phase function is a forward δ-peak of weight
// g² plus a P1 part, so the strongly forward part of the scattering is not forced into the diffuse field.
// Unlike the diffusion approximation it stays accurate where µa is not ≪ µs′ (within 3 % of a photon Monte
// Carlo up to µa/µs′ = 0.2, where Farrell's curve is 34 % high: docs/oximetry.md §5.5).
double deltaP1Reflectance(double mua_per_cm, double musp_per_cm, double refractive_index, double g);

class Sto2Calibration {
 public:
  // No correction (the plain Beer–Lambert estimate).
  static Sto2Calibration none();
  // The diffusion-theory curve for `model`'s bands, passbands and method. Internal error if the simulated
  // estimates are not monotone in the true StO2 (a band set that cannot rank saturations).
  static StatusOr<Sto2Calibration> diffusion(const OximetryModel& model,
                                             const spectral::ExtinctionTable& table,
                                             const DiffusionPrior& prior = {});
  // The curve conditioned on the fit's own blood magnitude c·L (docs/oximetry.md §5.4): the compression of
  // the estimate grows with µa/µs′, which the fitted c·L measures, so instead of the median over the prior
  // the curve weights each prior member by how well it predicts the observed c·L at the StO2 it implies:
  //   S(Ŝ, c·L) = Σ_p w_p S_p / Σ_p w_p,  S_p = Ŝ_p⁻¹(Ŝ),  w_p = exp(−½ (log10 c·L − log10 c·L_p(S_p))² /
  //   σ²),
  // σ = 0.1 decade, tabulated on a 201 × 97 grid over (Ŝ, log10 c·L) and interpolated bilinearly. The single
  // curve (`estimates()`, the prior's median) is kept for reporting. Same errors as diffusion().
  static StatusOr<Sto2Calibration> conditioned(const OximetryModel& model,
                                               const spectral::ExtinctionTable& table,
                                               const DiffusionPrior& prior = DiffusionPrior::wide());

  bool enabled() const { return !estimate_.empty(); }
  bool isConditioned() const { return !lut2_.empty(); }
  std::string name() const { return enabled() ? (isConditioned() ? "conditioned" : "diffusion") : "none"; }
  // True StO2 (fraction) for an estimate; estimates below the curve's start map to 0, above its end to 1.
  // NaN stays NaN. The conditioned calibration needs the fit's c·L (M·cm, OximetryModel::Fit::thb); without
  // it (or for the plain curve) the single curve is used.
  double apply(double estimate) const;
  double apply(double estimate, double thb_m_cm) const;
  // CV_32F maps; `thb_um_cm` (OximetryMaps::thb, µM·cm) is required by the conditioned calibration.
  void applyInPlace(cv::Mat& sto2) const;
  void applyInPlace(cv::Mat& sto2, const cv::Mat& thb_um_cm) const;

  // The curve: estimate (median over the prior) at true StO2 = 0, 0.01, …, 1, and the largest spread
  // (max − min over the prior, pp) at any point: the curve's own uncertainty.
  const std::vector<double>& estimates() const { return estimate_; }
  double spreadPp() const { return spread_pp_; }

  struct PriorCurves;  // per prior member: estimate and log10 c·L over the true StO2 grid (calibration.cpp)

 private:
  static StatusOr<Sto2Calibration> medianCurve(const PriorCurves& curves, const OximetryModel& model);
  std::vector<double> estimate_;  // monotone non-decreasing, index k ↔ true StO2 k/100
  double spread_pp_ = 0.0;
  // Conditioned: S on a (kCondS+1) × (kCondC+1) grid, row = Ŝ, column = log10 c·L in [lcl_min_, lcl_max_].
  std::vector<float> lut2_;
  double lcl_min_ = 0.0, lcl_max_ = 0.0;
};

}  // namespace mvhsi::oximetry
