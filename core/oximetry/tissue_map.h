// SPDX-License-Identifier: Apache-2.0
// What a clinician is shown: which pixels are tissue whose StO2 can be trusted (the tissue mask, one reason
// code per pixel), and the StO2 map smoothed over the tissue at a stated resolution in mm (a Gaussian of
// standard deviation σ on the tissue surface, normalised over the mask so background never bleeds in). The
// per-pixel map stays as it is (OximetryMaps::sto2); docs/oximetry.md §3.6 has the criteria and the choice of
// σ.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/oximetry/oximetry.h"
#include "core/spectral/cube.h"

namespace mvhsi::oximetry {

// Why a pixel is masked (the first reason that applies, in this order). Stored as uint8 in the mask TIFF.
enum class MaskReason : uint8_t {
  kTissue = 0,         // shown
  kNoData = 1,         // the calibration gave no reflectance (white too dark, R ≤ 0, non-finite)
  kSaturated = 2,      // the sample or the white at the camera's full scale in a fitted band
  kDark = 3,           // reflectance too low to fit (shadow, black cloth): noise dominates the fit
  kNoHaemoglobin = 4,  // no haemoglobin signal: THb at the noise floor (background objects)
  kSpecular = 5,       // a surface reflection on top of the tissue's: spectrally flat and bright
  kPoorFit = 6,        // the spectrum does not look like haemoglobin (relative residual too large)
};
inline constexpr int kMaskReasonCount = 7;
std::string_view maskReasonName(MaskReason reason);  // "tissue", "no_data", "saturated", …
// One line for the TIFF's description: "0 tissue, 1 no_data, …".
std::string maskReasonLegend();

// The thresholds and why (measured on the simulated wound model at the rig's noise, `sto2_map_report`; the
// percentiles of tissue and background pixels are in docs/oximetry.md §3.6).
struct TissueMaskOptions {
  // The criteria below test the means over window_px × window_px pixels (1: single pixels): they describe
  // the surface, which is smooth over a few pixels, while the noise that would trip them is per pixel (÷ 3 in
  // a 3 × 3 window). Calibration flags (no data, saturation) stay per pixel.
  int window_px = 3;
  // Mean reflectance over the fitted bands below this: too dark. At R = 0.01 the rig's photon-limited
  // per-band SNR is ~10 (white at 70 % of full well): one pixel's StO2 error is ~30 pp, ~3 pp after the
  // regularisation (which divides it by 2√π σ_px ≈ 10), and the log's noise bias (σ²/2 ≈ 0.5 % in A) is
  // still small; darker, NNLS clipping and that bias take over. Tissue on the wound model: ≥ 0.05 (0.1
  // percentile, the crater's shadowed wall); the dark blood phantom's silhouette goes down to ~0.02.
  double min_reflectance = 0.01;
  // THb (µM·cm, the maps' unit) below this: no haemoglobin. 1 µM·cm is ~5 µM of blood haemoglobin over the
  // visible path of ~2 mm that skin gives (35 µM reads 6.4 µM·cm), below any perfused tissue; the fit's
  // noise on haemoglobin-free surfaces reaches 2 µM·cm, which the flatness test below catches.
  double min_thb_uM_cm = 1.0;
  // Spectrally flat: min/max reflectance over the fitted bands at or above this. Haemoglobin's Q bands give
  // diffuse tissue ≤ 0.58 (p99; the 0.1 % above are highlights), haemoglobin-free surfaces ≥ 0.85.
  double flat_ratio = 0.7;
  // Flat and brighter than this: specular (a Fresnel reflection adds the same s to every band; diffuse tissue
  // stays ≤ 0.39 in the mean over the Q bands). Flat and darker: no haemoglobin (a grey background). A
  // highlight s reaches the flat ratio once s ≥ (flat_ratio − r)/(1 − flat_ratio) × the tissue's brightest
  // band (r: its min/max; 1.2× for skin at r ≈ 0.35); weaker ones stay shown.
  double specular_min_reflectance = 0.35;
  // Relative fit residual ‖y − Mc‖/‖y‖ above this: the spectrum is not haemoglobin's. Noise gives tissue
  // ≤ 0.47 (p99.9); 1 means the model explains nothing.
  double max_residual = 0.6;
};

// The mask (CV_8UC1 MaskReason codes) from the fitted maps and the calibrated cube's fitted bands.
cv::Mat tissueMask(const OximetryMaps& maps, const spectral::SpectralCube& reflectance,
                   const std::vector<int>& bands, const TissueMaskOptions& options = {});

// Pixel counts per reason, by maskReasonName.
std::vector<std::pair<std::string, long long>> maskCounts(const cv::Mat& mask);

struct RegularisationOptions {
  // Gaussian σ on the tissue, mm (0: no smoothing, the masked per-pixel map). The 10–90 % width of a step
  // edge in the result is ≈ 2.56 σ (in quadrature with the optics' own); white noise falls by 1/(2√π·σ_px).
  // Default 0.2 mm (docs/oximetry.md §3.6): the per-pixel noise (12 pp) falls to ~1 pp, within 0.2 pp of
  // the map's systematic floor, and the wound edge widens from 0.56 to 0.84 mm.
  double sigma_mm = 0.2;
  // The CCD's footprint on the tissue, mm per pixel, when no rig registration gives it (then stated as
  // nominal): the simulated rig's CCD, 6.45 µm pixels behind a 16 mm lens at ~175 mm.
  double nominal_pixel_mm = 0.0705;
};

// The shown map: StO2 smoothed over tissue pixels (mask == kTissue), NaN elsewhere.
struct RegularisedSto2 {
  cv::Mat sto2;              // CV_32FC1 fraction
  double sigma_mm = 0.0;     // as requested
  double pixel_mm = 0.0;     // the scale used
  double sigma_px = 0.0;     // sigma_mm / pixel_mm
  std::string pixel_source;  // where pixel_mm came from ("registration …" or "nominal …")
};

// Normalised convolution: G_σ * (S·w) / G_σ * w with w = 1 on tissue, 0 elsewhere; pixels outside the mask
// stay NaN. σ_px ≤ 0: the masked per-pixel map.
cv::Mat regulariseSto2(const cv::Mat& sto2, const cv::Mat& mask, double sigma_px);

}  // namespace mvhsi::oximetry
