// SPDX-License-Identifier: Apache-2.0
// `mvhsi oximetry --cube CUBE.hdr [--white W.hdr --dark D.hdr] [--method wide-gap|unmix] --out PREFIX`
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "core/oximetry/oximetry_run.h"

namespace mvhsi::tools {
namespace {

struct OximetryArgs {
  std::string cube, white, dark, out, method = "wide-gap", range = "500-620", calibration = "conditioned";
  double gap_nm = -1.0, fwhm_nm = 0.0, scale = 0.0, white_reflectance = 0.99;
  double sigma_mm = oximetry::RegularisationOptions{}.sigma_mm, pixel_mm = 0.0;
  bool gls = false, melanin = false, centre_extinction = false;
};

Status parseRange(const std::string& text, oximetry::BandSelection* sel) {
  double lo = 0.0, hi = 0.0;
  char dash = 0;
  if (std::sscanf(text.c_str(), "%lf%c%lf", &lo, &dash, &hi) != 3 || dash != '-' || !(hi > lo) || lo < 0.0) {
    return absl::InvalidArgumentError(
        fmt::format("--range: expected LO-HI in nm (e.g. 500-620), got '{}'", text));
  }
  sel->min_nm = lo;
  sel->max_nm = hi;
  return OkStatus();
}

void run(const OximetryArgs& a) {
  auto fail = [](const Status& s) {
    std::cerr << "mvhsi oximetry: " << messageOf(s) << "\n";
    throw CLI::RuntimeError(1);
  };
  oximetry::OximetryRequest req;
  req.cube = a.cube;
  if (!a.white.empty()) req.white = a.white;
  if (!a.dark.empty()) req.dark = a.dark;
  req.scale = a.scale;
  auto method = oximetry::parseMethod(a.method);
  if (!method.ok()) fail(method.status());
  req.model.method = *method;
  req.model.gap_nm = a.gap_nm;
  req.model.gls = a.gls;
  req.model.melanin = a.melanin;
  req.model.default_fwhm_nm = a.fwhm_nm;
  req.model.band_average = !a.centre_extinction;
  req.reflectance.white_reflectance = a.white_reflectance;
  if (a.calibration != "conditioned" && a.calibration != "diffusion" && a.calibration != "none") {
    fail(absl::InvalidArgumentError(
        fmt::format("--calibration: expected conditioned, diffusion or none, got '{}'", a.calibration)));
  }
  req.diffusion_calibration = a.calibration != "none";
  req.conditioned_calibration = a.calibration == "conditioned";
  if (Status s = parseRange(a.range, &req.selection); !s.ok()) fail(s);
  if (!(a.sigma_mm >= 0.0) || !(a.pixel_mm >= 0.0)) {
    fail(absl::InvalidArgumentError("--sigma-mm and --pixel-mm must be ≥ 0"));
  }
  req.regularisation.sigma_mm = a.sigma_mm;
  req.regularise = false;

  const auto table = spectral::ExtinctionTable::prahl();
  auto result = oximetry::runOximetry(req, table);
  if (!result.ok()) fail(result.status());
  oximetry::regulariseRun(*result, req.regularisation, a.pixel_mm, "--pixel-mm");
  auto files = oximetry::writeOximetryOutputs(a.out, *result);
  if (!files.ok()) fail(files.status());
  nlohmann::json j = oximetry::summaryJson(*result);
  std::vector<std::string> outputs;
  for (const auto& f : *files) outputs.push_back(f.string());
  j["outputs"] = outputs;
  std::cout << j.dump(2) << "\n";
}

}  // namespace

void register_oximetry(CLI::App& app) {
  auto args = std::make_shared<OximetryArgs>();
  auto* cmd = app.add_subcommand("oximetry",
                                 "StO2 / THb maps from a spectral cube (ENVI, multi-page TIFF or capture)");
  cmd->add_option("--cube", args->cube,
                  "Cube: ENVI .hdr (any cube with wavelengths), multi-page TIFF, or a capture directory")
      ->required();
  cmd->add_option("--white", args->white,
                  "White reference cube (same bands); without it the cube is reflectance");
  cmd->add_option("--dark", args->dark, "Dark frame cube (needs --white)");
  cmd->add_option("--method", args->method,
                  "wide-gap (second derivative, the paper's) or unmix (Beer-Lambert)")
      ->capture_default_str();
  cmd->add_option("--out", args->out,
                  "Output prefix: PREFIX_sto2.tif, _thb.tif, _residual.tif, _quality.tif, _mask.tif, "
                  "_sto2_regularised.tif, _sto2.png")
      ->required();
  cmd->add_option("--range", args->range, "Fit only bands within LO-HI nm")->capture_default_str();
  cmd->add_option("--sigma-mm", args->sigma_mm, "Shown map: Gaussian sigma on the tissue, mm (0 = per pixel)")
      ->capture_default_str();
  cmd->add_option("--pixel-mm", args->pixel_mm,
                  "CCD footprint on the tissue, mm per pixel (default: the simulated rig's nominal 0.0705)");
  cmd->add_option("--gap", args->gap_nm,
                  "wide-gap stencil gap in nm (0 = neighbouring bands; default automatic)");
  cmd->add_option("--fwhm", args->fwhm_nm,
                  "Passband FWHM (nm) for bands whose file gives none (LCTF 7, OL490 2)");
  cmd->add_option("--scale", args->scale, "Divide the cube by this first (e.g. 10000 for reflectance x 1e4)");
  cmd->add_option("--white-reflectance", args->white_reflectance, "Reflectance of the white tile")
      ->capture_default_str();
  cmd->add_option(
         "--calibration", args->calibration,
         "StO2 calibration: conditioned (diffusion forward model over a wide prior, conditioned on the "
         "fitted c*L; default), diffusion (single median curve, as ref. 12) or none (plain Beer-Lambert fit)")
      ->capture_default_str();
  cmd->add_flag("--gls", args->gls, "wide-gap: generalised least squares (then identical to unmix)");
  cmd->add_flag("--melanin", args->melanin, "unmix: also fit a melanin baseline (needs >= 6 bands)");
  cmd->add_flag("--centre-extinction", args->centre_extinction,
                "Use extinction at band centres instead of averaging over the passband (for comparison)");
  cmd->callback([args] { run(*args); });
}

}  // namespace mvhsi::tools
