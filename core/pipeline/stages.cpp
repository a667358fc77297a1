// SPDX-License-Identifier: Apache-2.0
#include "core/pipeline/stages.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <system_error>

#include "core/io/image.h"
#include "core/oximetry/render.h"
#include "core/pipeline/surface_provider.h"
#include "core/spectral/tiff_cube.h"

namespace mvhsi::pipeline {
namespace {

namespace fs = std::filesystem;

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json registrationJson(const registration::Registration& r) {
  nlohmann::json H = nlohmann::json::array();
  for (int i = 0; i < 3; ++i)
    H.push_back({r.moving_to_fixed(i, 0), r.moving_to_fixed(i, 1), r.moving_to_fixed(i, 2)});
  return {{"source", r.source},   {"model", std::string(registration::modelName(r.model))},
          {"inliers", r.inliers}, {"matches", r.matches},
          {"rms_px", r.rms_px},   {"median_px", r.median_px},
          {"max_px", r.max_px},   {"ccd_to_centre", H}};
}

// The rig's sidecar when there is one and it reads; an unreadable one is a warning naming it, and the next
// source is used (the reconstruction is unaffected).
std::optional<registration::Registration> readSidecar(Run& run, std::string& warning) {
  const PipelineOptions& o = run.options;
  if (o.registration_file || !o.use_stored_registration) return std::nullopt;
  const fs::path side = registrationSidecar(*o.rig);
  std::error_code ec;
  if (!fs::exists(side, ec)) return std::nullopt;
  auto loaded = registration::loadRegistration(side);
  if (loaded.ok()) return std::move(loaded).value();
  warning = fmt::format(
      "the rig's stored registration {} cannot be read ({}); falling back to {}. Re-create it with "
      "`mvhsi register --capture <target capture> --rig {}`, or delete it",
      side.string(), messageOf(loaded.status()),
      run.surface->ccd_to_centre ? "the transform in the rig file" : "SIFT matching on this capture",
      o.rig->string());
  run.results.warnings.push_back(warning);
  return std::nullopt;
}

// The first source that applies: --registration, the sidecar, the rig file, SIFT on this capture.
StatusOr<registration::Registration> chooseRegistration(Run& run, std::string& sidecar_warning) {
  const PipelineOptions& o = run.options;
  std::optional<registration::Registration> sidecar = readSidecar(run, sidecar_warning);
  if (o.registration_file) return registration::loadRegistration(*o.registration_file);
  if (sidecar) return *sidecar;
  if (o.use_stored_registration && run.surface->ccd_to_centre) return *run.surface->ccd_to_centre;
  const spectral::SpectralCube& refl = run.oximetry.reflectance;
  const int band = o.registration_band_nm > 0.0 ? refl.findBand(o.registration_band_nm, 1e9) : -1;
  const cv::Mat ccd = band >= 0 ? refl.plane(band) : refl.bandMean();
  return registration::registerImages(ccd, run.surface->centre_view, o.registration);
}

struct Sto2Stats {
  double mean = std::nan(""), median = std::nan(""), sd = std::nan("");
};

Sto2Stats statsOf(const std::vector<float>& sto2) {
  std::vector<float> valid;
  for (float s : sto2) {
    if (std::isfinite(s)) valid.push_back(s);
  }
  Sto2Stats st;
  if (valid.empty()) return st;
  double sum = 0.0, sum2 = 0.0;
  for (float s : valid) {
    sum += s;
    sum2 += static_cast<double>(s) * s;
  }
  const double n = static_cast<double>(valid.size());
  st.mean = sum / n;
  st.sd = valid.size() > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1.0))) : 0.0;
  std::nth_element(valid.begin(), valid.begin() + static_cast<long>(valid.size() / 2), valid.end());
  st.median = valid[valid.size() / 2];
  return st;
}

// The CCD's footprint on the tissue, mm per pixel: the registration's local scale (CCD → centre-view pixels,
// at the CCD's centre) times the centre camera's mm per pixel at the surface's median depth. 0 without a
// surface and a registration.
double ccdPixelMm(const Run& run, std::string* source) {
  if (!run.surface || !run.registration || run.surface->ply.positions.empty()) return 0.0;
  std::vector<float> z;
  for (const cv::Vec3f& p : run.surface->ply.positions)
    if (std::isfinite(p[2]) && p[2] > 0.0f) z.push_back(p[2]);
  if (z.empty()) return 0.0;
  std::nth_element(z.begin(), z.begin() + static_cast<long>(z.size() / 2), z.end());
  const double depth = z[z.size() / 2];
  const registration::Registration& r = *run.registration;
  const cv::Point2d c((r.moving_size.width - 1) / 2.0, (r.moving_size.height - 1) / 2.0);
  const cv::Point2d o = r.apply(c), dx = r.apply(c + cv::Point2d(1, 0)) - o,
                    dy = r.apply(c + cv::Point2d(0, 1)) - o;
  const double scale = std::sqrt(std::abs(dx.x * dy.y - dx.y * dy.x));
  *source =
      fmt::format("registration ({:.3f} centre-view px per CCD px) at the surface's median depth {:.1f} mm",
                  scale, depth);
  return scale * depth / run.surface->centre_camera.fx();
}

// `written` is how writing `path` went; a written file is listed in results.json.
Status writeOutput(Run& run, const fs::path& path, const Status& written) {
  MVHSI_RETURN_IF_ERROR(written);
  run.files.push_back(path);
  return OkStatus();
}

// The fused surface as it is stored: the DSLR colour moves to texture_red/green/blue so that red/green/blue
// can carry the StO2 display colour (what MeshLab shows), and the fusion's quality flags are stored as uchar
// (the reconstruction's layers come typed: recon::cloudToPly, meshToPly).
Status compactForFile(io::PlyData& ply) {
  if (!ply.colors.empty()) {
    static constexpr const char* kTexture[] = {"texture_blue", "texture_green", "texture_red"};
    for (int c = 2; c >= 0; --c) {
      std::vector<float> channel(ply.vertexCount());
      for (size_t i = 0; i < channel.size(); ++i) channel[i] = ply.colors[i][c];
      MVHSI_RETURN_IF_ERROR(ply.setProperty(kTexture[c], std::move(channel), io::PlyType::kUInt8));
    }
  }
  if (io::PlyProperty* p = ply.property("quality")) p->type = io::PlyType::kUInt8;
  return OkStatus();
}

// Without fusion the reconstruction's surface is the capture's only geometry: written unless already kept.
Status keepUnfusedSurface(Run& run) {
  if (!run.surface || run.options.keep.mesh) return OkStatus();
  const bool mesh = !run.surface->ply.faces.empty();
  if (!mesh && run.options.keep.cloud) return OkStatus();
  const fs::path path = run.out_dir / "reconstruction" / (mesh ? "mesh.ply" : "cloud.ply");
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);  // a provider that wrote nothing there
  return writeOutput(run, path, io::writePly(path, run.surface->ply));
}

}  // namespace

Status runOximetry(Run& run) {
  run.progress("oximetry", kOximetryStart, "calibrating reflectance and fitting StO2");
  const auto table = spectral::ExtinctionTable::prahl();
  oximetry::OximetryRequest req;
  req.cube = run.capture_dir;
  req.model = run.options.model;
  req.selection = run.options.selection;
  req.reflectance = run.options.reflectance;
  req.diffusion_calibration = run.options.diffusion_calibration;
  req.conditioned_calibration = run.options.conditioned_calibration;
  req.regularise = false;  // writeOximetryMaps, once the registration gives the pixel scale
  MVHSI_ASSIGN_OR_RETURN(run.oximetry, oximetry::runOximetry(req, table));
  run.results.capture_id = run.oximetry.capture_id;
  run.progress(
      "oximetry", kReconStart,
      fmt::format("StO2 mean {:.1f} % over {:.0f} % of the pixels", 100.0 * run.oximetry.summary.mean_sto2,
                  100.0 * run.oximetry.summary.valid_fraction));
  return OkStatus();
}

void reconstructSurface(Run& run, const SurfaceProvider& provider) {
  if (!run.options.rig) run.skip = "no rig calibration given (--rig): oximetry only";
  if (run.skip.empty() && !provider) run.skip = "this build has no 3-D reconstruction: oximetry only";
  if (!run.skip.empty()) {
    run.results.reconstruction = {{"skipped", run.skip}};
    return;
  }
  run.progress("reconstruction", kReconStart, "reconstructing the surface from the five views");
  auto s = provider(
      run.capture_dir, *run.options.rig, run.out_dir, [&](std::string_view, double f, std::string_view m) {
        run.progress("reconstruction",
                     kReconStart + std::clamp(f, 0.0, 1.0) * (kRegistrationStart - kReconStart), m);
      });
  if (!s.ok()) {
    run.skip = fmt::format("reconstruction failed: {}", messageOf(s.status()));
    run.results.reconstruction = {{"error", messageOf(s.status())}};
    run.results.warnings.push_back(run.skip);
    return;
  }
  run.surface = std::move(s).value();
  run.results.reconstruction = run.surface->report;
  run.files.insert(run.files.end(), run.surface->files.begin(), run.surface->files.end());
}

Status registerCcd(Run& run) {
  if (!run.surface) return OkStatus();
  run.progress("registration", kRegistrationStart, "registering the CCD image onto the DSLR centre view");
  std::string sidecar_warning;
  StatusOr<registration::Registration> r = chooseRegistration(run, sidecar_warning);
  nlohmann::json section;
  if (r.ok()) {
    run.registration = std::move(r).value();
    section = registrationJson(*run.registration);
    const fs::path out = run.out_dir / "registration.json";
    MVHSI_RETURN_IF_ERROR(writeOutput(run, out, registration::saveRegistration(out, *run.registration)));
  } else {
    section = {{"error", messageOf(r.status())}};
    run.results.warnings.push_back(fmt::format("registration failed: {}", messageOf(r.status())));
    run.skip = "registration failed";
  }
  if (!sidecar_warning.empty()) section["warning"] = sidecar_warning;
  run.results.registration = std::move(section);
  return OkStatus();
}

Status writeOximetryMaps(Run& run) {
  std::string source;
  const double pixel_mm = ccdPixelMm(run, &source);
  oximetry::regulariseRun(run.oximetry, run.options.regularisation, pixel_mm, source);
  MVHSI_ASSIGN_OR_RETURN(
      std::vector<fs::path> files,
      oximetry::writeOximetryOutputs(run.out_dir / "oximetry", run.oximetry, run.options.keep.diagnostics));
  run.files.insert(run.files.end(), files.begin(), files.end());
  run.results.oximetry = oximetry::summaryJson(run.oximetry);
  return OkStatus();
}

Status fuseOntoSurface(Run& run) {
  if (!run.surface || !run.registration) {
    run.results.fusion = {{"skipped", run.skip}};
    return keepUnfusedSurface(run);
  }
  run.progress("fusion", kFusionStart, "sampling StO2 at the surface points");
  const Surface& surface = *run.surface;
  const registration::Registration& reg = *run.registration;
  // The surface and the centre view show the regularised, masked map; thb and residual stay per pixel.
  oximetry::OximetryMaps shown = run.oximetry.maps;
  shown.sto2 = run.oximetry.shown.sto2;
  MVHSI_ASSIGN_OR_RETURN(fusion::PointOximetry v,
                         fusion::sampleAtPoints(surface.ply.positions, surface.centre_camera, reg, shown));
  for (const auto& p : v.ccd_px) {
    run.centre_px.push_back(std::isfinite(p.x) ? cv::Point2f(reg.apply(cv::Point2d(p)))
                                               : cv::Point2f(NAN, NAN));
  }
  io::PlyData fused = surface.ply;
  MVHSI_RETURN_IF_ERROR(fusion::attachToPly(fused, v));
  MVHSI_RETURN_IF_ERROR(compactForFile(fused));
  fused = fusion::colourMapped(fused, v);
  fused.comments.push_back(fmt::format("mvhsi fuse, capture {}", run.oximetry.capture_id));
  fused.comments.push_back(
      "sto2: fraction 0-1; thb: uM*cm (relative); residual: relative fit residual; "
      "quality: flags (32 = outside the hyperspectral image); texture_red/green/blue: the DSLR colour");
  const fs::path& out = run.out_dir;
  MVHSI_RETURN_IF_ERROR(
      writeOutput(run, out / "surface_oximetry.ply", io::writePly(out / "surface_oximetry.ply", fused)));
  const auto centre = fusion::mapsInCentreView(shown, reg, surface.centre_view.size());
  if (run.options.keep.centre_sto2) {
    MVHSI_RETURN_IF_ERROR(
        writeOutput(run, out / "centre_sto2.tif",
                    spectral::writeFloatTiff(out / "centre_sto2.tif", centre.sto2,
                                             "StO2 (fraction), regularised over the tissue mask, in the DSLR "
                                             "centre-view grid; NaN = masked or outside the CCD")));
  }
  // 80 % colour: the photograph's texture shows through, the colours stay readable against the bar.
  constexpr double kOverlayAlpha = 0.8;
  MVHSI_RETURN_IF_ERROR(writeOutput(
      run, out / "centre_overlay.png",
      io::writeImage(
          out / "centre_overlay.png",
          oximetry::withColourBar(fusion::overlay(surface.centre_view, centre.sto2, kOverlayAlpha), false))));
  const Sto2Stats st = statsOf(v.sto2);
  run.results.fusion = {
      {"vertices", v.sto2.size()},
      {"valid_vertices", v.valid},
      {"valid_fraction", v.sto2.empty() ? 0.0 : static_cast<double>(v.valid) / v.sto2.size()},
      {"mean_sto2", num(st.mean)},
      {"median_sto2", num(st.median)},
      {"sd_sto2", num(st.sd)}};
  run.values = std::move(v);
  run.fused = true;
  return OkStatus();
}

void regionStatistics(Run& run) {
  if (!run.options.regions) return;
  auto regions = fusion::readRegions(*run.options.regions);
  if (!regions.ok()) {
    run.results.warnings.push_back(messageOf(regions.status()));
    return;
  }
  // Per-pixel values (a region's mean is the unbiased average; no smoothing needed), over the tissue mask
  // only.
  oximetry::OximetryMaps tissue = run.oximetry.maps;
  tissue.sto2 = run.oximetry.maps.sto2.clone();
  tissue.sto2.setTo(std::numeric_limits<float>::quiet_NaN(),
                    run.oximetry.mask != static_cast<uint8_t>(oximetry::MaskReason::kTissue));
  nlohmann::json list = nlohmann::json::array();
  for (const fusion::Region& region : *regions) {
    if (!region.ccd_frame && !run.registration) {
      run.results.warnings.push_back(fmt::format(
          "region '{}' is drawn on the centre view but there is no registration: skipped", region.name));
      continue;
    }
    const registration::Registration identity;
    auto st = fusion::regionStats(region, tissue, run.registration ? *run.registration : identity,
                                  run.values ? &*run.values : nullptr, run.values ? &run.centre_px : nullptr);
    if (st.ok()) {
      list.push_back(fusion::regionStatsJson(*st));
    } else {
      run.results.warnings.push_back(messageOf(st.status()));
    }
  }
  run.results.regions = list;
}

}  // namespace mvhsi::pipeline
