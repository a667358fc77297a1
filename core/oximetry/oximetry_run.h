// SPDX-License-Identifier: Apache-2.0
// One oximetry run from files to result files, shared by `mvhsi oximetry` and `mvhsi fuse`: read a cube
// (ENVI, multi-page TIFF or a capture directory), calibrate it against white/dark references (or take it as
// reflectance), fit StO2, write the maps and a colour-mapped picture, and summarise.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/oximetry/calibration.h"
#include "core/oximetry/oximetry.h"
#include "core/oximetry/tissue_map.h"
#include "core/spectral/cube.h"
#include "core/spectral/reflectance.h"

namespace mvhsi::oximetry {

struct OximetryRequest {
  // An ENVI header (.hdr or its data file), a multi-page TIFF (.tif/.tiff, one band per page with band JSON),
  // or a capture directory (manifest.json; white/dark come from the capture unless given below).
  std::filesystem::path cube;
  std::optional<std::filesystem::path> white, dark;  // same formats; white without dark → zero dark
  // > 0: divide the cube by this before use (e.g. 10000 for reflectance stored as integers ×10⁴).
  double scale = 0.0;
  ModelOptions model;
  BandSelection selection;
  spectral::ReflectanceOptions reflectance;
  // Map the Beer–Lambert estimate through the diffusion-theory calibration curve (calibration.h). Off: the
  // plain linear-fit StO2.
  bool diffusion_calibration = true;
  // With the calibration on: condition it on the fitted c·L over DiffusionPrior::wide() (Sto2Calibration::
  // conditioned, the default, `--calibration conditioned`), or the single median curve over `prior`
  // (`--calibration diffusion`). docs/oximetry.md §5.4.
  bool conditioned_calibration = true;
  DiffusionPrior prior;
  TissueMaskOptions mask;
  RegularisationOptions regularisation;
  // false: leave OximetryRun::shown empty, for a caller that learns the pixel scale later (the pipeline,
  // from the registration) and calls regulariseRun itself.
  bool regularise = true;
};

struct OximetryRun {
  spectral::SpectralCube reflectance;  // calibrated cube (all bands), CV_32F
  cv::Mat reflectance_quality;         // calibration flags OR-ed over all bands (ReflectanceResult::quality)
  std::vector<cv::Mat> band_quality;   // calibration flags per band; maps.quality ORs only the model's bands
  OximetryMaps maps;                   // per pixel (sto2 is the raw per-pixel map)
  cv::Mat mask;                        // CV_8UC1 MaskReason codes (tissue_map.h)
  RegularisedSto2 shown;               // what figures and the fused surface show
  std::vector<int> cube_bands;         // the model's bands in `reflectance`
  MapSummary summary;
  std::string capture_id;
  Method method = Method::WideGap;
  std::string model_description;
  std::vector<double> wavelengths_nm, fwhm_nm;  // the bands the model used
  bool calibrated = false;                      // true when white/dark references were applied
  Sto2Calibration sto2_calibration;             // applied to maps.sto2 (none() when off)
  std::vector<std::string> notes;
};

// Reads one cube file (ENVI or multi-page TIFF by extension). NotFound / InvalidArgument / DataLoss as the
// readers.
StatusOr<spectral::SpectralCube> readCubeFile(const std::filesystem::path& path,
                                              std::vector<std::string>* notes);

// Errors name the file and say what to do: FailedPrecondition when a cube of raw counts has no white
// reference (median value > 2 cannot be a reflectance), the readers' and the model's errors otherwise.
StatusOr<OximetryRun> runOximetry(const OximetryRequest& request, const spectral::ExtinctionTable& table);

// Smooths run.maps.sto2 over run.mask into run.shown with options.sigma_mm at `pixel_mm` (≤ 0: the nominal
// scale), `source` saying where the scale came from.
void regulariseRun(OximetryRun& run, const RegularisationOptions& options, double pixel_mm,
                   const std::string& source);

// Writes <prefix>_sto2.tif (float32 0–1 per pixel, NaN where the fit failed), <prefix>_thb.tif (µM·cm),
// <prefix>_residual.tif (a diagnostic: only with `diagnostics`), <prefix>_quality.tif (uint8 QualityFlag
// bits), <prefix>_mask.tif (uint8 MaskReason codes), <prefix>_sto2_regularised.tif (float32, NaN outside the
// mask) and <prefix>_sto2.png (the regularised map on viridis over the grey band mean, with its colour bar),
// atomically. Returns the paths written.
StatusOr<std::vector<std::filesystem::path>> writeOximetryOutputs(const std::filesystem::path& prefix,
                                                                  const OximetryRun& run,
                                                                  bool diagnostics = true);

// Counts of pixels with each quality bit set, keyed by qualityFlagNames() names.
nlohmann::json qualityCounts(const cv::Mat& quality);

// Pixel counts per mask reason, keyed by maskReasonName (empty object for an empty mask).
nlohmann::json maskCountsJson(const cv::Mat& mask);

// The run's summary as JSON (StO2 as fractions 0–1, THb in µM·cm).
nlohmann::json summaryJson(const OximetryRun& run);

}  // namespace mvhsi::oximetry
