// SPDX-License-Identifier: Apache-2.0
#include "core/pipeline/pipeline.h"

#include <system_error>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/calib/calibration_file.h"
#include "core/capture/manifest.h"
#include "core/pipeline/stages.h"
#include "mvhsi/version.h"

namespace mvhsi::pipeline {
namespace {

namespace fs = std::filesystem;

std::string roleOf(const std::string& name) {
  static constexpr std::pair<const char*, const char*> kRoles[] = {
      {"oximetry_sto2.tif", "sto2"},
      {"oximetry_thb.tif", "thb"},
      {"oximetry_residual.tif", "residual"},
      {"oximetry_quality.tif", "quality"},
      {"oximetry_sto2.png", "sto2_preview"},
      {"oximetry_mask.tif", "tissue_mask"},
      {"oximetry_sto2_regularised.tif", "sto2_regularised"},
      {"registration.json", "registration"},
      {"surface_oximetry.ply", "fused_surface"},
      {"centre_sto2.tif", "sto2_centre_view"},
      {"centre_overlay.png", "overlay"},
  };
  for (const auto& [file, role] : kRoles) {
    if (name == file) return role;
  }
  return "reconstruction";
}

// The DSLR still named by the manifest, if the capture has one on disk; else why not.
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

// Every file written, with its size and SHA-256: computed once, here, right after the stages wrote them.
StatusOr<std::vector<capture::FileEntry>> listing(const std::vector<fs::path>& files,
                                                  const fs::path& out_dir) {
  std::vector<capture::FileEntry> list;
  for (const auto& f : files) {
    capture::FileEntry e;
    MVHSI_ASSIGN_OR_RETURN(e.sha256, sha256File(f));
    std::error_code ec;
    const auto bytes = fs::file_size(f, ec);
    e.bytes = ec ? 0 : bytes;
    e.path = fs::relative(f, out_dir, ec).generic_string();
    e.role = roleOf(e.path);
    list.push_back(std::move(e));
  }
  return list;
}

// results.json, last: what ran, each part's summary and every file.
Status writeResults(Run& run, const Clock& clock) {
  run.progress("write", kWriteStart, "writing results.json");
  capture::Results& res = run.results;
  MVHSI_ASSIGN_OR_RETURN(res.files, listing(run.files, run.out_dir));
  res.fused = run.fused;
  res.complete = res.warnings.empty() && (run.fused || !run.options.rig || !run.dslr);
  res.notes = run.oximetry.notes;
  res.created_at = calib::isoUtc(clock.wallNow());
  return writeFileAtomic(run.out_dir / capture::kResultsFile, res.dump());
}

}  // namespace

StatusOr<KeepOutputs> parseKeep(std::string_view list) {
  KeepOutputs keep;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string_view item = list.substr(start, comma - start);
    if (item == "cloud") {
      keep.cloud = true;
    } else if (item == "mesh") {
      keep.mesh = true;
    } else if (item == "centre-sto2") {
      keep.centre_sto2 = true;
    } else if (item == "diagnostics") {
      keep.diagnostics = true;
    } else if (!item.empty() && item != "none") {
      return absl::InvalidArgumentError(fmt::format(
          "--keep: unknown output '{}' (expected cloud, mesh, centre-sto2, diagnostics or none)", item));
    }
    start = comma + 1;
  }
  return keep;
}

StatusOr<PipelineResult> processCapture(const fs::path& capture_dir, const PipelineOptions& options,
                                        const SurfaceProvider& surface_provider, const ProgressFn& progress,
                                        const Clock& clock) {
  Run run{.capture_dir = capture_dir,
          .out_dir = options.out_dir.empty() ? capture_dir / "processed" : options.out_dir,
          .options = options,
          .progress = progress ? progress : [](std::string_view, double, std::string_view) {}};
  std::error_code ec;
  fs::create_directories(run.out_dir, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        fmt::format("{}: cannot create the output directory ({})", run.out_dir.string(), ec.message()));
  }
  run.results.software.version = kVersion;
  run.results.software.git = gitRevision();

  MVHSI_RETURN_IF_ERROR(runOximetry(run));
  run.dslr = dslrShot(capture_dir, &run.skip);
  reconstructSurface(run, surface_provider);
  MVHSI_RETURN_IF_ERROR(registerCcd(run));
  MVHSI_RETURN_IF_ERROR(writeOximetryMaps(run));
  MVHSI_RETURN_IF_ERROR(fuseOntoSurface(run));
  regionStatistics(run);
  MVHSI_RETURN_IF_ERROR(writeResults(run, clock));

  PipelineResult result;
  result.results = run.results.toJson();
  result.outputs = run.files;
  result.outputs.push_back(run.out_dir / capture::kResultsFile);
  result.fused = run.fused;
  result.warnings = run.results.warnings;
  run.progress("write", 1.0, "done");
  return result;
}

}  // namespace mvhsi::pipeline
