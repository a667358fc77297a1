// SPDX-License-Identifier: Apache-2.0
// The hyperspectral module: the CCD (where the DSLR was, with its residual misalignment) behind the mirror
// tube, one frame per request: signal = exposure · Σ_λ source(λ)·filter(λ)·QE(λ)·R_pixel(λ)·Δλ (≤ 1 nm
// steps), with ring-light geometry, defocus, vignetting, binning, ROI, shot/dark/read noise, bias and
// quantisation. Geometry (rays, hits, lighting) is computed once per target and cached; per frame only the
// spectral integration and the sensor run.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "core/base/status.h"
#include "sim/rig.h"
#include "sim/scene.h"
#include "sim/spectral_model.h"

namespace mvhsi::sim {

// Relative spectral power on a uniform grid (linear interpolation, 0 outside).
struct SampledSpectrum {
  double start_nm = 380.0;
  double step_nm = 1.0;
  std::vector<double> values;
  double at(double nm) const;
  double endNm() const { return values.empty() ? start_nm : start_nm + step_nm * double(values.size() - 1); }
  // A halogen lamp (Planck, 1 at 560 nm) over 380–780 nm at 1 nm, or one OL490 band (Gaussian FWHM, peak 1).
  static SampledSpectrum halogen(double temperature_k);
  static SampledSpectrum band(double centre_nm, double fwhm_nm);
};

struct FilterBand {
  double centre_nm = 550.0;
  double fwhm_nm = 7.0;
  double peak_transmission = 1.0;
};

struct SpectralFrameRequest {
  SampledSpectrum illumination;      // light on the target (sum of the sources that are on); empty = dark
  std::optional<FilterBand> filter;  // LCTF in the path
  double exposure_s = 0.1;
  double gain = 1.0;
  int binning = 1;
  cv::Rect roi;  // unbinned sensor pixels; empty = full sensor
  int bit_depth = 12;
  double step_nm = 0.5;          // integration step, ≤ 1 nm
  bool white_reference = false;  // render the Spectralon tile instead of the scene
  double time_s = 0.0;
  uint64_t seed = 1;
};

struct SpectralTruth {
  cv::Mat sto2, thb, scatter;  // CV_32FC1 per CCD pixel (full sensor), NaN where not tissue
  cv::Mat point, normal;       // CV_32FC3, DSLR frame, mm
  cv::Mat view_id, object_id;  // CV_8UC1
  cv::Mat dslr_uv;             // CV_32FC2: DSLR pixel where this CCD pixel's surface point appears in the
                               // centre view (NaN if hidden there): the co-registration truth
};

class SpectralRenderer {
 public:
  SpectralRenderer(std::shared_ptr<const Rig> rig, std::shared_ptr<const Scene> scene);
  ~SpectralRenderer();

  // CV_16UC1 frame of size roi/binning, values < 2^bit_depth. InvalidArgument/OutOfRange for bad settings.
  StatusOr<cv::Mat> render(const SpectralFrameRequest& request);
  // Electron rate (e⁻/s) per unbinned pixel before the sensor noise (for tests and exposure control).
  StatusOr<cv::Mat> signalRate(const SpectralFrameRequest& request);
  SpectralTruth truth(double time_s);

  // The quadrature rule of a request: λ_k and w_k = Φ·source·filter·QE·Δλ (e⁻/s per unit reflectance on
  // the reference white geometry).
  static SpectralGrid integrationGrid(const SpectralFrameRequest& request, const CcdConfig& ccd);
  // Exposure (s) that puts the white reference at `fraction` of full well on the axis.
  double autoExposure(const SpectralFrameRequest& request, double fraction = 0.7) const;
  const CameraModel& camera() const;

 private:
  struct Geometry;
  const Geometry& geometry(bool white);
  // Every pixel's shading samples and truth, and its unfolded depth (for the blur).
  void traceSamples(const PixelRayMap& rays, Geometry* g, std::vector<float>* depth) const;
  // Blur (thin-lens defocus + diffraction at 550 nm + lens) and vignetting maps.
  void opticsMaps(const PixelRayMap& rays, Geometry* g, const std::vector<float>& depth) const;
  std::shared_ptr<const Rig> rig_;
  std::shared_ptr<const Scene> scene_;
  std::shared_ptr<const Scene> white_;
  std::mutex mutex_;
  std::unique_ptr<Geometry> scene_geo_, white_geo_;
  std::map<std::pair<int, int>, std::shared_ptr<const NoiseTexture>> blurred_;  // (material, σ in 10 µm)
};

}  // namespace mvhsi::sim
