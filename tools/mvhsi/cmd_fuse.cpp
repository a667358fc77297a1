// SPDX-License-Identifier: Apache-2.0
// `mvhsi fuse CAPTURE_DIR [--rig rig.yml] [--out DIR] [--progress json]`: oximetry + reconstruction +
// registration + StO2 on the surface, results.json. With `--progress json` stdout carries one JSON object per
// line (docs/oximetry.md, "Progress protocol"):
//   {"stage":"oximetry","progress":0.25,"message":"…"}          while running (progress non-decreasing, 0–1)
//   {"done":true,"ok":true,"complete":true,"fused":true,"outputs":[…],"results":"…/results.json","warnings":[]}
//   {"done":true,"ok":false,"error":"…","code":"NOT_FOUND"}      on failure (exit code 1; the status code's
//   name)
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "core/base/clock.h"
#include "core/pipeline/pipeline.h"
#include "core/pipeline/surface_provider.h"

namespace mvhsi::tools {
namespace {

struct FuseArgs {
  std::string capture, rig, out, progress = "text", method = "wide-gap", regions, registration,
                                 range = "500-620";
  std::string model = "homography", matcher = "ncc", z_range, calibration = "conditioned", keep = "none";
  double band_nm = 0.0;
  double sigma_mm = oximetry::RegularisationOptions{}.sigma_mm;
  int mesh_step = pipeline::kSurfaceMeshStep;
};

void emit(const nlohmann::json& j) {
  std::cout << j.dump() << "\n" << std::flush;  // one line per event: the daemon reads line by line
}

StatusOr<recon::ReconstructionOptions> reconstructionOptions(const FuseArgs& a) {
  recon::ReconstructionOptions ro;
  ro.matcher = a.matcher;
  ro.mesh_step = a.mesh_step;
  if (!a.z_range.empty() && (std::sscanf(a.z_range.c_str(), "%lf:%lf", &ro.z_min_mm, &ro.z_max_mm) != 2 ||
                             !(ro.z_max_mm > ro.z_min_mm))) {
    return absl::InvalidArgumentError(fmt::format("--z-range: expected MIN:MAX in mm, got '{}'", a.z_range));
  }
  return ro;
}

// One capture; `cache` (may be null) keeps the rig's reconstructor for the next one.
void run(const FuseArgs& a, pipeline::ReconstructorCache* cache) {
  const bool json = a.progress == "json";
  auto fail = [&](const Status& s) {
    if (json)
      emit({{"done", true},
            {"ok", false},
            {"error", messageOf(s)},
            {"code", absl::StatusCodeToString(s.code())}});
    std::cerr << "mvhsi fuse: " << messageOf(s) << "\n";
    throw CLI::RuntimeError(1);
  };
  if (a.progress != "json" && a.progress != "text") {
    fail(absl::InvalidArgumentError(fmt::format("--progress: expected json or text, got '{}'", a.progress)));
  }
  pipeline::PipelineOptions o;
  if (!a.rig.empty()) o.rig = a.rig;
  o.out_dir = a.out;
  auto method = oximetry::parseMethod(a.method);
  if (!method.ok()) fail(method.status());
  o.model.method = *method;
  if (a.calibration != "conditioned" && a.calibration != "diffusion" && a.calibration != "none") {
    fail(absl::InvalidArgumentError(
        fmt::format("--calibration: expected conditioned, diffusion or none, got '{}'", a.calibration)));
  }
  o.diffusion_calibration = a.calibration != "none";
  o.conditioned_calibration = a.calibration == "conditioned";
  double lo = 0, hi = 0;
  char dash = 0;
  if (std::sscanf(a.range.c_str(), "%lf%c%lf", &lo, &dash, &hi) != 3 || dash != '-' || !(hi > lo)) {
    fail(absl::InvalidArgumentError(fmt::format("--range: expected LO-HI in nm, got '{}'", a.range)));
  }
  o.selection = {lo, hi};
  if (!(a.sigma_mm >= 0.0)) fail(absl::InvalidArgumentError("--sigma-mm must be ≥ 0"));
  o.regularisation.sigma_mm = a.sigma_mm;
  if (!a.regions.empty()) o.regions = a.regions;
  if (!a.registration.empty()) o.registration_file = a.registration;
  auto model = registration::parseModel(a.model);
  if (!model.ok()) fail(model.status());
  o.registration.model = *model;
  o.registration_band_nm = a.band_nm;
  auto keep = pipeline::parseKeep(a.keep);
  if (!keep.ok()) fail(keep.status());
  o.keep = *keep;

  double last = 0.0;
  const pipeline::ProgressFn progress = [&](std::string_view stage, double f, std::string_view message) {
    last = std::max(last, f);  // the protocol promises non-decreasing progress
    if (json) {
      emit({{"stage", std::string(stage)}, {"progress", last}, {"message", std::string(message)}});
    } else {
      std::cerr << fmt::format("[{:3.0f}%] {}: {}\n", 100.0 * last, stage, message);
    }
  };
  SteadyClock clock;
  auto ro = reconstructionOptions(a);
  if (!ro.ok()) fail(ro.status());
  auto result = pipeline::processCapture(
      a.capture, o, pipeline::reconstructionProvider(*ro, clock, o.keep, cache), progress, clock);
  if (!result.ok()) fail(result.status());
  std::vector<std::string> outputs;
  for (const auto& f : result->outputs) outputs.push_back(f.string());
  const std::string results = outputs.empty() ? "" : outputs.back();
  if (json) {
    emit({{"done", true},
          {"ok", true},
          {"complete", result->results.value("complete", false)},
          {"fused", result->fused},
          {"outputs", outputs},
          {"results", results},
          {"warnings", result->warnings}});
  } else {
    for (const auto& w : result->warnings) std::cerr << "mvhsi fuse: warning: " << w << "\n";
    std::cout << result->results.dump(2) << "\n";
  }
}

// Freed image buffers stay in the heap for the next stage (and, in the worker, the next capture) instead of
// going back to the kernel, which would fault every page in again: on the demo capture a one-shot run takes
// 620 000 → 180 000 minor faults, 1.7 → 0.6 s of system CPU, for 6 % more peak memory; the worker keeps its
// peak heap between captures (a third of its faults, ~0.4 s of CPU per capture).
void keepFreedMemory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
}

// --serve: a worker that stays up between captures (the daemon's processing): libraries loaded, thread pool
// running, the rig's reconstructor prepared once. Each stdin line is one job, a JSON object
//   {"capture": DIR, "out": DIR, "regions": FILE (optional)}
// answered with the same progress lines and final done line as a single `--progress json` run; the other
// options are those of the command line. It ends at the end of its input.
void serve(const FuseArgs& base) {
  pipeline::ReconstructorCache cache;
  if (!base.rig.empty()) {
    // Prepared before the first job arrives, so the first capture finds it warm. A rig that cannot be read
    // fails each job with its reason instead.
    auto ro = reconstructionOptions(base);
    if (auto e = cache.get(base.rig); e.ok() && ro.ok()) (void)(*e)->prepare(*ro);
  }
  cv::parallel_for_(cv::Range(0, 64), [](const cv::Range&) {});  // starts the thread pool now
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    FuseArgs a = base;
    a.progress = "json";
    try {
      const nlohmann::json job = nlohmann::json::parse(line);
      a.capture = job.at("capture").get<std::string>();
      a.out = job.value("out", std::string());
      a.regions = job.value("regions", std::string());
    } catch (const nlohmann::json::exception& e) {
      emit({{"done", true}, {"ok", false}, {"error", fmt::format("--serve: bad job line ({})", e.what())}});
      continue;
    }
    try {
      run(a, &cache);
    } catch (const CLI::RuntimeError&) {
      // Reported on its done line; the worker takes the next job.
    }
  }
}

}  // namespace

void register_fuse(CLI::App& app) {
  auto args = std::make_shared<FuseArgs>();
  auto* cmd =
      app.add_subcommand("fuse", "Capture → StO2 maps, 3-D surface, registration, StO2 on the surface");
  auto* capture = cmd->add_option("capture", args->capture,
                                  "Capture directory (manifest.json, spectral/, reference/, dslr/)");
  auto serving = std::make_shared<bool>(false);
  cmd->add_flag("--serve", *serving,
                "Worker: one JSON job per stdin line {capture, out, regions}, JSON progress on stdout")
      ->excludes(capture);
  cmd->add_option("--rig", args->rig, "Rig calibration (without it: oximetry only)");
  cmd->add_option("--out", args->out, "Output directory (default CAPTURE/processed)");
  cmd->add_option("--progress", args->progress, "text (stderr) or json (JSON lines on stdout)")
      ->capture_default_str();
  cmd->add_option("--method", args->method, "Oximetry: wide-gap or unmix")->capture_default_str();
  cmd->add_option("--range", args->range, "Oximetry fit range LO-HI nm")->capture_default_str();
  cmd->add_option("--calibration", args->calibration,
                  "StO2 calibration: conditioned (default), diffusion or none")
      ->capture_default_str();
  cmd->add_option("--sigma-mm", args->sigma_mm,
                  "Shown StO2 map: Gaussian sigma on the tissue, mm (0 = per pixel, masked)")
      ->capture_default_str();
  cmd->add_option("--regions", args->regions, "Region polygons (JSON) for statistics");
  cmd->add_option("--registration", args->registration,
                  "Reuse this CCD→centre-view transform (JSON or rig YAML)");
  cmd->add_option("--registration-model", args->model, "homography, affine or similarity")
      ->capture_default_str();
  cmd->add_option("--registration-band", args->band_nm, "CCD band (nm) to match; default the band mean");
  cmd->add_option("--matcher", args->matcher, "Reconstruction: stereo matcher")->capture_default_str();
  cmd->add_option("--keep", args->keep,
                  "Also write reconstruction/cloud.ply (dense cloud, ~50 MB) and/or mesh.ply (the fused "
                  "surface repeats it), centre_sto2.tif (StO2 in the centre view), the per-pixel diagnostic "
                  "maps (oximetry_residual.tif, reconstruction/confidence.tiff, spread.tiff): a list of "
                  "cloud, mesh, centre-sto2, diagnostics, or none")
      ->capture_default_str();
  cmd->add_option("--mesh-step", args->mesh_step,
                  "Reconstruction: vertex spacing of the fused surface (centre-view px)")
      ->capture_default_str();
  cmd->add_option("--z-range", args->z_range,
                  "Reconstruction: depth range MIN:MAX mm (default: the rig's volume)");
  cmd->callback([args, serving] {
    keepFreedMemory();
    if (*serving) return serve(*args);
    if (args->capture.empty()) {
      std::cerr << "mvhsi fuse: a capture directory is required (or --serve)\n";
      throw CLI::RuntimeError(2);
    }
    run(*args, nullptr);
  });
}

}  // namespace mvhsi::tools
