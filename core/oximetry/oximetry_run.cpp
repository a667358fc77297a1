// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/oximetry_run.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <system_error>

#include "core/base/atomic_file.h"
#include "core/oximetry/render.h"
#include "core/spectral/capture_cube.h"
#include "core/spectral/envi.h"
#include "core/spectral/tiff_cube.h"

namespace mvhsi::oximetry {
namespace {

namespace fs = std::filesystem;

std::string lowerExt(const fs::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

double sampledMedian(const cv::Mat& plane) {
  cv::Mat f;
  plane.convertTo(f, CV_32F);
  std::vector<float> v;
  const size_t n = f.total(), step = std::max<size_t>(1, n / 8192);
  for (size_t i = 0; i < n; i += step) {
    const float x = f.ptr<float>()[i];
    if (std::isfinite(x)) v.push_back(x);
  }
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

StatusOr<spectral::SpectralCube> scaled(const spectral::SpectralCube& cube, double scale) {
  std::vector<cv::Mat> planes;
  for (const cv::Mat& p : cube.planes()) {
    cv::Mat f;
    p.convertTo(f, CV_32F, 1.0 / scale);
    planes.push_back(f);
  }
  return spectral::SpectralCube::create(std::move(planes), cube.bands(), cube.provenance(), cube.quantity());
}

}  // namespace

StatusOr<spectral::SpectralCube> readCubeFile(const fs::path& path, std::vector<std::string>* notes) {
  const std::string ext = lowerExt(path);
  if (ext == ".tif" || ext == ".tiff") return spectral::readTiffCube(path);
  return spectral::readEnvi(path, notes);
}

StatusOr<OximetryRun> runOximetry(const OximetryRequest& req, const spectral::ExtinctionTable& table) {
  OximetryRun run;
  spectral::SpectralCube sample;
  std::optional<spectral::CalibrationFrames> frames;
  std::error_code ec;
  if (fs::is_directory(req.cube, ec)) {
    MVHSI_ASSIGN_OR_RETURN(spectral::CaptureSpectral cap, spectral::readCaptureSpectral(req.cube));
    if (cap.kind == capture::CaptureKind::Reference) {
      return absl::FailedPreconditionError(fmt::format(
          "{}: capture {} is a reference capture (white/dark only); oximetry needs a subject capture",
          req.cube.string(), cap.capture_id));
    }
    run.notes = cap.notes;
    run.capture_id = cap.capture_id;
    sample = std::move(cap.sample);
    if (!req.white) {
      auto f = cap.calibrationFrames();
      if (!f.ok()) return f.status();
      frames = std::move(f).value();
    }
  } else {
    MVHSI_ASSIGN_OR_RETURN(sample, readCubeFile(req.cube, &run.notes));
    run.capture_id = sample.provenance().capture_id;
  }
  if (req.scale > 0.0) {
    MVHSI_ASSIGN_OR_RETURN(sample, scaled(sample, req.scale));
    run.notes.push_back(fmt::format("cube divided by {}", req.scale));
  }
  if (req.white) {
    spectral::CalibrationFrames f;
    MVHSI_ASSIGN_OR_RETURN(f.white, readCubeFile(*req.white, &run.notes));
    if (req.dark) {
      MVHSI_ASSIGN_OR_RETURN(f.dark, readCubeFile(*req.dark, &run.notes));
    }
    frames = std::move(f);
  } else if (req.dark) {
    return absl::InvalidArgumentError(fmt::format(
        "{}: a dark frame without a white reference cannot calibrate; pass --white too", req.dark->string()));
  }

  spectral::ReflectanceResult refl;
  if (frames) {
    auto r = spectral::computeReflectance(sample, *frames, req.reflectance);
    if (!r.ok()) return annotate(r.status(), req.cube.string());
    refl = std::move(r).value();
    run.calibrated = true;
  } else {
    // No references: the cube must already be reflectance. Raw counts would silently give nonsense.
    const double med = sampledMedian(sample.plane(sample.bandCount() / 2));
    if (sample.quantity() == spectral::CubeQuantity::Counts && med > 2.0) {
      return absl::FailedPreconditionError(
          fmt::format("{}: values look like raw counts (median {:g} in band {}), not reflectance, and no "
                      "white reference was "
                      "given: pass --white (and --dark), or --scale if the file stores scaled reflectance",
                      req.cube.string(), med, sample.bandCount() / 2));
    }
    auto r = spectral::reflectanceFromCube(sample, req.reflectance);
    if (!r.ok()) return annotate(r.status(), req.cube.string());
    refl = std::move(r).value();
    run.notes.push_back("no white/dark references: cube values taken as reflectance");
  }
  for (auto& n : refl.notes) run.notes.push_back(std::move(n));

  auto model = OximetryModel::forCube(refl.reflectance, table, req.model, req.selection);
  if (!model.ok()) return annotate(model.status(), req.cube.string());
  run.method = req.model.method;
  run.model_description = model->describe();
  run.wavelengths_nm = model->wavelengthsNm();
  run.fwhm_nm = model->fwhmsNm();
  for (size_t i = 0; i < run.fwhm_nm.size(); ++i) {
    if (run.fwhm_nm[i] == 0.0) {
      run.notes.push_back(
          fmt::format("band {:g} nm has no FWHM: centre-wavelength extinction used (pass --fwhm)",
                      run.wavelengths_nm[i]));
    }
  }
  // Only the fitted bands' calibration flags mask a pixel: a band outside the model (saturated, say) says
  // nothing about this pixel's StO2. refl.quality (all bands) and the per-band layers stay in the run.
  MVHSI_ASSIGN_OR_RETURN(run.maps,
                         computeOximetry(refl.reflectance, refl.qualityOf(model->cubeBandIndices()), *model));
  if (req.diffusion_calibration) {
    auto cal = req.conditioned_calibration ? Sto2Calibration::conditioned(*model, table)
                                           : Sto2Calibration::diffusion(*model, table, req.prior);
    if (!cal.ok()) return annotate(cal.status(), req.cube.string());
    run.sto2_calibration = std::move(cal).value();
    run.sto2_calibration.applyInPlace(run.maps.sto2, run.maps.thb);
  }
  run.summary = summarizeMaps(run.maps);
  run.cube_bands = model->cubeBandIndices();
  run.mask = tissueMask(run.maps, refl.reflectance, run.cube_bands, req.mask);
  run.reflectance = std::move(refl.reflectance);
  run.reflectance_quality = std::move(refl.quality);
  run.band_quality = std::move(refl.band_quality);
  if (req.regularise) regulariseRun(run, req.regularisation, 0.0, "");
  return run;
}

void regulariseRun(OximetryRun& run, const RegularisationOptions& options, double pixel_mm,
                   const std::string& source) {
  RegularisedSto2& r = run.shown;
  const bool measured = pixel_mm > 0.0 && std::isfinite(pixel_mm);
  r.pixel_mm = measured ? pixel_mm : options.nominal_pixel_mm;
  r.pixel_source = measured ? source : "nominal (the simulated rig's CCD footprint; no registration)";
  r.sigma_mm = options.sigma_mm;
  r.sigma_px = r.sigma_mm / r.pixel_mm;
  r.sto2 = regulariseSto2(run.maps.sto2, run.mask, r.sigma_px);
}

StatusOr<std::vector<fs::path>> writeOximetryOutputs(const fs::path& prefix, const OximetryRun& run,
                                                     bool diagnostics) {
  std::error_code ec;
  if (prefix.has_parent_path()) fs::create_directories(prefix.parent_path(), ec);
  if (ec) {
    return absl::PermissionDeniedError(fmt::format("{}: cannot create the output directory ({})",
                                                   prefix.parent_path().string(), ec.message()));
  }
  auto name = [&](const char* suffix) {
    fs::path p = prefix;
    p += suffix;
    return p;
  };
  std::vector<fs::path> out;
  const std::string desc = fmt::format("mvhsi oximetry, {}", run.model_description);
  MVHSI_RETURN_IF_ERROR(
      spectral::writeFloatTiff(name("_sto2.tif"), run.maps.sto2, "StO2 (fraction 0-1); " + desc));
  out.push_back(name("_sto2.tif"));
  MVHSI_RETURN_IF_ERROR(spectral::writeFloatTiff(name("_thb.tif"), run.maps.thb,
                                                 "THb = HbO2 + Hb, c*L in uM*cm (relative); " + desc));
  out.push_back(name("_thb.tif"));
  if (diagnostics) {
    MVHSI_RETURN_IF_ERROR(spectral::writeFloatTiff(name("_residual.tif"), run.maps.residual,
                                                   "relative fit residual |y - Mc|/|y|; " + desc));
    out.push_back(name("_residual.tif"));
  }
  MVHSI_RETURN_IF_ERROR(io::writeTiffPages(name("_mask.tif"),
                                           {{run.mask, "tissue mask, reason codes: " + maskReasonLegend()}},
                                           spectral::spectralTiffOptions()));
  out.push_back(name("_mask.tif"));
  const RegularisedSto2& shown = run.shown;
  MVHSI_RETURN_IF_ERROR(spectral::writeFloatTiff(
      name("_sto2_regularised.tif"), shown.sto2,
      fmt::format("StO2 (fraction 0-1) smoothed over the tissue mask, Gaussian sigma {:g} mm = {:.2f} px at "
                  "{:.4f} mm/px ({}); NaN outside the mask; {}",
                  shown.sigma_mm, shown.sigma_px, shown.pixel_mm, shown.pixel_source, desc)));
  out.push_back(name("_sto2_regularised.tif"));
  MVHSI_RETURN_IF_ERROR(io::writeTiffPages(name("_quality.tif"),
                                           {{run.maps.quality,
                                             "quality flags: 1 saturated, 2 white too dark, 4 R<=0, 8 "
                                             "non-finite, 16 fit invalid"}},
                                           spectral::spectralTiffOptions()));
  out.push_back(name("_quality.tif"));
  std::vector<uchar> png;
  try {
    cv::imencode(".png", renderSto2(shown.sto2, run.reflectance.bandMean()), png);
  } catch (const cv::Exception& e) {
    return absl::InternalError(
        fmt::format("{}: PNG encoding failed ({})", name("_sto2.png").string(), e.what()));
  }
  MVHSI_RETURN_IF_ERROR(writeFileAtomic(
      name("_sto2.png"), std::string_view(reinterpret_cast<const char*>(png.data()), png.size())));
  out.push_back(name("_sto2.png"));
  return out;
}

nlohmann::json qualityCounts(const cv::Mat& quality) {
  long long counts[8] = {};
  for (int y = 0; y < quality.rows; ++y) {
    const uint8_t* q = quality.ptr<uint8_t>(y);
    for (int x = 0; x < quality.cols; ++x) {
      for (int b = 0; b < 8; ++b) counts[b] += (q[x] >> b) & 1;
    }
  }
  nlohmann::json j = nlohmann::json::object();
  for (int b = 0; b < 8; ++b) {
    const std::string n = spectral::qualityFlagNames(static_cast<uint8_t>(1 << b));
    if (!n.empty()) j[n] = counts[b];
  }
  return j;
}

nlohmann::json maskCountsJson(const cv::Mat& mask) {
  nlohmann::json j = nlohmann::json::object();
  if (mask.empty()) return j;
  for (const auto& [name, n] : maskCounts(mask)) j[name] = n;
  return j;
}

namespace {

// The per-pixel statistics over the tissue mask only (the summary counts every fitted pixel, background
// included).
nlohmann::json tissueSummaryJson(const OximetryRun& run) {
  if (run.mask.empty()) return nullptr;
  const cv::Mat roi = run.mask == static_cast<uint8_t>(MaskReason::kTissue);
  const MapSummary s = summarizeMaps(run.maps, roi);
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"pixels", s.pixels},
          {"mean_sto2", num(s.mean_sto2)},
          {"median_sto2", num(s.median_sto2)},
          {"sd_sto2", num(s.sd_sto2)},
          {"p05_sto2", num(s.p05_sto2)},
          {"p95_sto2", num(s.p95_sto2)},
          {"mean_thb_uM_cm", num(s.mean_thb)}};
}

}  // namespace

nlohmann::json summaryJson(const OximetryRun& run) {
  const MapSummary& s = run.summary;
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {
      {"capture_id", run.capture_id},
      {"model", run.model_description},
      {"method", std::string(methodName(run.method))},
      {"bands_nm", run.wavelengths_nm},
      {"fwhm_nm", run.fwhm_nm},
      {"calibrated", run.calibrated},
      {"sto2_calibration",
       run.sto2_calibration.enabled()
           ? nlohmann::json{{"name", run.sto2_calibration.name()},
                            {"model", run.sto2_calibration.isConditioned()
                                          ? "delta-P1 transport approximation over the wide "
                                            "prior, conditioned on the fitted c*L"
                                          : "delta-P1 transport approximation, median over the "
                                            "prior"},
                            {"spread_pp", run.sto2_calibration.spreadPp()}}
           : nlohmann::json{{"name", "none"}}},
      {"width", run.maps.sto2.cols},
      {"height", run.maps.sto2.rows},
      {"pixels", s.pixels},
      {"valid_pixels", s.valid_pixels},
      {"valid_fraction", s.valid_fraction},
      {"mean_sto2", num(s.mean_sto2)},
      {"median_sto2", num(s.median_sto2)},
      {"sd_sto2", num(s.sd_sto2)},
      {"p05_sto2", num(s.p05_sto2)},
      {"p95_sto2", num(s.p95_sto2)},
      {"mean_thb_uM_cm", num(s.mean_thb)},
      {"median_residual", num(s.median_residual)},
      {"quality_counts", qualityCounts(run.maps.quality)},
      {"mask_counts", maskCountsJson(run.mask)},
      {"tissue", tissueSummaryJson(run)},
      {"regularised",
       {{"sigma_mm", run.shown.sigma_mm},
        {"sigma_px", run.shown.sigma_px},
        {"pixel_mm", run.shown.pixel_mm},
        {"pixel_scale_source", run.shown.pixel_source},
        {"edge_width_10_90_mm", 2.563 * run.shown.sigma_mm}}},
      {"notes", run.notes},
  };
}

}  // namespace mvhsi::oximetry
