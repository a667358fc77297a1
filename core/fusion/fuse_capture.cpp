// SPDX-License-Identifier: Apache-2.0
#include "core/fusion/fuse_capture.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <system_error>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/calib/calibration_file.h"
#include "core/capture/manifest.h"
#include "core/fusion/recon_surface.h"
#include "core/oximetry/oximetry_run.h"
#include "core/spectral/tiff_cube.h"
#include "mvhsi/version.h"

namespace mvhsi::fusion {
namespace {

namespace fs = std::filesystem;

// Overall progress fractions at which each stage starts.
constexpr double kOximetryStart = 0.02, kReconStart = 0.25, kRegistrationStart = 0.80, kFusionStart = 0.88,
                 kWriteStart = 0.95;

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

Status writePng(const fs::path& path, const cv::Mat& image) {
  std::vector<uchar> png;
  try {
    cv::imencode(".png", image, png);
  } catch (const cv::Exception& e) {
    return absl::InternalError(fmt::format("{}: PNG encoding failed ({})", path.string(), e.what()));
  }
  return writeFileAtomic(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

std::string roleOf(const std::string& name) {
  static constexpr std::pair<const char*, const char*> kRoles[] = {
      {"oximetry_sto2.tif", "sto2"},
      {"oximetry_thb.tif", "thb"},
      {"oximetry_residual.tif", "residual"},
      {"oximetry_quality.tif", "quality"},
      {"oximetry_sto2.png", "sto2_preview"},
      {"registration.json", "registration"},
      {"surface_oximetry.ply", "fused_surface"},
      {"surface_sto2_colour.ply", "fused_surface_colour"},
      {"centre_sto2.tif", "sto2_centre_view"},
      {"centre_overlay.png", "overlay"},
  };
  for (const auto& [file, role] : kRoles) {
    if (name == file) return role;
  }
  return "reconstruction";
}

// The DSLR still named by the manifest, if the capture has one on disk.
std::optional<fs::path> dslrShot(const fs::path& capture_dir, std::string* why_not) {
  auto m = capture::readManifest(capture_dir);
  if (!m.ok()) {
    *why_not = messageOf(m.status());
    return std::nullopt;
  }
  if (!m->dslr || m->dslr->file.empty()) {
    *why_not = "the capture has no DSLR shot (spectral only)";
    return std::nullopt;
  }
  const fs::path f = capture_dir / m->dslr->file;
  std::error_code ec;
  if (!fs::exists(f, ec)) {
    *why_not = fmt::format("the manifest lists a DSLR shot but {} is missing", f.string());
    return std::nullopt;
  }
  return f;
}

nlohmann::json registrationJson(const registration::Registration& r) {
  nlohmann::json H = nlohmann::json::array();
  for (int i = 0; i < 3; ++i)
    H.push_back({r.moving_to_fixed(i, 0), r.moving_to_fixed(i, 1), r.moving_to_fixed(i, 2)});
  return {{"source", r.source},   {"model", std::string(registration::modelName(r.model))},
          {"inliers", r.inliers}, {"matches", r.matches},
          {"rms_px", r.rms_px},   {"median_px", r.median_px},
          {"max_px", r.max_px},   {"ccd_to_centre", H}};
}

}  // namespace

StatusOr<FuseResult> fuseCapture(const fs::path& capture_dir, const FuseOptions& options,
                                 const SurfaceProvider& surface_provider, const ProgressFn& progress_in,
                                 const Clock& clock) {
  const ProgressFn progress = progress_in ? progress_in : [](std::string_view, double, std::string_view) {};
  const fs::path out_dir = options.out_dir.empty() ? capture_dir / "processed" : options.out_dir;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        fmt::format("{}: cannot create the output directory ({})", out_dir.string(), ec.message()));
  }
  FuseResult result;
  nlohmann::json& res = result.results;
  res["schema"] = "mvhsi.results/1";
  res["software"] = {{"name", "mvhsi"}, {"version", kVersion}, {"git", gitRevision()}};
  std::vector<fs::path> files;

  // 1. Oximetry: the part every capture must give.
  progress("oximetry", kOximetryStart, "calibrating reflectance and fitting StO2");
  const auto table = spectral::ExtinctionTable::prahl();
  oximetry::OximetryRequest req;
  req.cube = capture_dir;
  req.model = options.model;
  req.selection = options.selection;
  req.reflectance = options.reflectance;
  req.diffusion_calibration = options.diffusion_calibration;
  req.conditioned_calibration = options.conditioned_calibration;
  MVHSI_ASSIGN_OR_RETURN(oximetry::OximetryRun run, oximetry::runOximetry(req, table));
  res["capture_id"] = run.capture_id;
  MVHSI_ASSIGN_OR_RETURN(std::vector<fs::path> oxi_files,
                         oximetry::writeOximetryOutputs(out_dir / "oximetry", run));
  files.insert(files.end(), oxi_files.begin(), oxi_files.end());
  res["oximetry"] = oximetry::summaryJson(run);
  progress("oximetry", kReconStart,
           fmt::format("StO2 mean {:.1f} % over {:.0f} % of the pixels", 100.0 * run.summary.mean_sto2,
                       100.0 * run.summary.valid_fraction));

  // 2. Reconstruction, when the capture and the options allow it.
  std::string skip;
  std::optional<fs::path> dslr = dslrShot(capture_dir, &skip);
  if (!options.rig) skip = "no rig calibration given (--rig): oximetry only";
  if (skip.empty() && !surface_provider) skip = "this build has no 3-D reconstruction: oximetry only";
  std::optional<Surface> surface;
  if (skip.empty()) {
    progress("reconstruction", kReconStart, "reconstructing the surface from the five views");
    auto s = surface_provider(
        capture_dir, *options.rig, out_dir, [&](std::string_view, double f, std::string_view m) {
          progress("reconstruction",
                   kReconStart + std::clamp(f, 0.0, 1.0) * (kRegistrationStart - kReconStart), m);
        });
    if (s.ok()) {
      surface = std::move(s).value();
      res["reconstruction"] = surface->report;
      files.insert(files.end(), surface->files.begin(), surface->files.end());
    } else {
      skip = fmt::format("reconstruction failed: {}", messageOf(s.status()));
      res["reconstruction"] = {{"error", messageOf(s.status())}};
      result.warnings.push_back(skip);
    }
  } else {
    res["reconstruction"] = {{"skipped", skip}};
  }

  // 3. Registration of the CCD onto the centre view.
  std::optional<registration::Registration> reg;
  if (surface) {
    progress("registration", kRegistrationStart, "registering the CCD image onto the DSLR centre view");
    StatusOr<registration::Registration> r = absl::UnknownError("");
    // The rig's sidecar, when there is one. Unreadable (corrupt, truncated, wrong schema): a warning naming
    // the file, and the next source is used; the reconstruction above is unaffected.
    std::optional<registration::Registration> sidecar;
    std::string sidecar_warning;
    if (!options.registration_file && options.use_stored_registration) {
      const fs::path side = registrationSidecar(*options.rig);
      if (fs::exists(side, ec)) {
        auto loaded = registration::loadRegistration(side);
        if (loaded.ok()) {
          sidecar = std::move(loaded).value();
        } else {
          sidecar_warning = fmt::format(
              "the rig's stored registration {} cannot be read ({}); falling back to {}. Re-create it with "
              "`mvhsi register --capture <target capture> --rig {}`, or delete it",
              side.string(), messageOf(loaded.status()),
              surface->ccd_to_centre ? "the transform in the rig file" : "SIFT matching on this capture",
              options.rig->string());
          result.warnings.push_back(sidecar_warning);
        }
      }
    }
    if (options.registration_file) {
      r = registration::loadRegistration(*options.registration_file);
    } else if (sidecar) {
      r = *sidecar;
    } else if (options.use_stored_registration && surface->ccd_to_centre) {
      r = *surface->ccd_to_centre;
    } else {
      cv::Mat ccd;
      const int band = options.registration_band_nm > 0.0
                           ? run.reflectance.findBand(options.registration_band_nm, 1e9)
                           : -1;
      ccd = band >= 0 ? run.reflectance.plane(band) : run.reflectance.bandMean();
      r = registration::registerImages(ccd, surface->centre_view, options.registration);
    }
    if (r.ok()) {
      reg = std::move(r).value();
      res["registration"] = registrationJson(*reg);
      MVHSI_RETURN_IF_ERROR(registration::saveRegistration(out_dir / "registration.json", *reg));
      files.push_back(out_dir / "registration.json");
    } else {
      res["registration"] = {{"error", messageOf(r.status())}};
      result.warnings.push_back(fmt::format("registration failed: {}", messageOf(r.status())));
      skip = "registration failed";
    }
    if (!sidecar_warning.empty()) res["registration"]["warning"] = sidecar_warning;
  }

  // 4. StO2 on the surface.
  std::optional<PointOximetry> values;
  std::vector<cv::Point2f> centre_px;
  if (surface && reg) {
    progress("fusion", kFusionStart, "sampling StO2 at the surface points");
    MVHSI_ASSIGN_OR_RETURN(PointOximetry v,
                           sampleAtPoints(surface->ply.positions, surface->centre_camera, *reg, run.maps));
    for (const auto& p : v.ccd_px) {
      centre_px.push_back(std::isfinite(p.x) ? cv::Point2f(reg->apply(cv::Point2d(p)))
                                             : cv::Point2f(NAN, NAN));
    }
    io::PlyData fused = surface->ply;
    MVHSI_RETURN_IF_ERROR(attachToPly(fused, v));
    fused.comments.push_back(fmt::format("mvhsi fuse, capture {}", run.capture_id));
    fused.comments.push_back(
        "sto2: fraction 0-1; thb: uM*cm (relative); residual: relative fit residual; "
        "quality: flags (32 = outside the hyperspectral image)");
    MVHSI_RETURN_IF_ERROR(io::writePly(out_dir / "surface_oximetry.ply", fused));
    files.push_back(out_dir / "surface_oximetry.ply");
    MVHSI_RETURN_IF_ERROR(io::writePly(out_dir / "surface_sto2_colour.ply", colourMapped(fused, v)));
    files.push_back(out_dir / "surface_sto2_colour.ply");
    const auto centre = mapsInCentreView(run.maps, *reg, surface->centre_view.size());
    MVHSI_RETURN_IF_ERROR(spectral::writeFloatTiff(out_dir / "centre_sto2.tif", centre.sto2,
                                                   "StO2 (fraction) in the DSLR centre-view grid"));
    files.push_back(out_dir / "centre_sto2.tif");
    MVHSI_RETURN_IF_ERROR(
        writePng(out_dir / "centre_overlay.png", overlay(surface->centre_view, centre.sto2)));
    files.push_back(out_dir / "centre_overlay.png");
    std::vector<float> valid;
    for (float s : v.sto2) {
      if (std::isfinite(s)) valid.push_back(s);
    }
    double mean = std::nan(""), median = std::nan(""), sd = std::nan("");
    if (!valid.empty()) {
      double sum = 0.0, sum2 = 0.0;
      for (float s : valid) {
        sum += s;
        sum2 += static_cast<double>(s) * s;
      }
      const double n = static_cast<double>(valid.size());
      mean = sum / n;
      sd = valid.size() > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1.0))) : 0.0;
      std::nth_element(valid.begin(), valid.begin() + static_cast<long>(valid.size() / 2), valid.end());
      median = valid[valid.size() / 2];
    }
    res["fusion"] = {{"vertices", v.sto2.size()},
                     {"valid_vertices", v.valid},
                     {"valid_fraction", v.sto2.empty() ? 0.0 : static_cast<double>(v.valid) / v.sto2.size()},
                     {"mean_sto2", num(mean)},
                     {"median_sto2", num(median)},
                     {"sd_sto2", num(sd)}};
    values = std::move(v);
    result.fused = true;
  } else {
    res["fusion"] = {{"skipped", skip}};
  }

  // 5. Regions.
  if (options.regions) {
    auto regions = readRegions(*options.regions);
    if (!regions.ok()) {
      result.warnings.push_back(messageOf(regions.status()));
    } else {
      nlohmann::json list = nlohmann::json::array();
      for (const Region& region : *regions) {
        if (!region.ccd_frame && !reg) {
          result.warnings.push_back(fmt::format(
              "region '{}' is drawn on the centre view but there is no registration: skipped", region.name));
          continue;
        }
        const registration::Registration identity;
        auto st = regionStats(region, run.maps, reg ? *reg : identity, values ? &*values : nullptr,
                              values ? &centre_px : nullptr);
        if (st.ok()) {
          list.push_back(regionStatsJson(*st));
        } else {
          result.warnings.push_back(messageOf(st.status()));
        }
      }
      res["regions"] = list;
    }
  }

  // 6. results.json last, listing every file with its checksum.
  progress("write", kWriteStart, "writing results.json");
  nlohmann::json listing = nlohmann::json::array();
  for (const auto& f : files) {
    MVHSI_ASSIGN_OR_RETURN(std::string sum, sha256File(f));
    const auto bytes = fs::file_size(f, ec);
    const std::string rel = fs::relative(f, out_dir, ec).generic_string();
    listing.push_back({{"path", rel}, {"sha256", sum}, {"bytes", ec ? 0 : bytes}, {"role", roleOf(rel)}});
  }
  res["files"] = listing;
  res["fused"] = result.fused;
  res["complete"] = result.warnings.empty() && (result.fused || !options.rig || !dslr);
  res["warnings"] = result.warnings;
  res["notes"] = run.notes;
  res["created_at"] = calib::isoUtc(clock.wallNow());
  MVHSI_RETURN_IF_ERROR(writeFileAtomic(out_dir / "results.json", res.dump(2) + "\n"));
  result.outputs = files;
  result.outputs.push_back(out_dir / "results.json");
  progress("write", 1.0, "done");
  return result;
}

}  // namespace mvhsi::fusion
