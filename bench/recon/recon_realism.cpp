// SPDX-License-Identifier: Apache-2.0
// recon_realism: how much each of the simulated rig's realism effects degrades the 3-D metrology. A report,
// not a timing benchmark.
//
// For each configuration — the clean renders of the acceptance tests, then one effect at a time added, then
// the rig's defaults (every effect on) and the defaults with a Bayer sensor — it renders the flat and the
// Ø 57.70 mm cylindrical checkerboards at full resolution and measures, with the sim's TRUE rig (so
// calibration error is not mixed in): corner plane RMS, mean 3-D corner error, corner-fitted cylinder Ø, and
// the dense NCC surface of both boards (coverage, RMS over the best 95 % of the board's centre-view region).
// Renders are cached on disk like the acceptance tests' (build/test-cache/sim). Prints a Markdown table
// (docs/reconstruction.md).
//
//   bench/recon/recon_realism [--only NAME [--set KEY=VALUE]…]   (--set: extra sim parameters, for diagnosis)
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/metrology/corners.h"
#include "core/metrology/fit.h"
#include "core/recon/reconstructor.h"
#include "tests/core/support/sim_support.h"
#include "tests/core/support/truth_errors.h"

namespace {

using namespace mvhsi;
using mvhsi::testing::merged;

struct Config {
  const char* name;
  const char* effect;
  std::map<std::string, std::string> params;  // on top of the clean renders (or of the defaults)
  bool from_defaults = false;
};

struct Row {
  double plane_rms = NAN, corner_err = NAN, diameter_err = NAN;
  testing::SurfaceErrors flat, cylinder;
  std::string error;
};

Row measure(const Config& c) {
  Row row;
  const auto params = c.from_defaults ? c.params : merged(testing::cleanParams(), c.params);
  auto flat = testing::renderSimScene("checkerboard_flat", params, true);
  auto cyl = testing::renderSimScene("checkerboard_cylinder", params, true);
  if (!flat.ok() || !cyl.ok()) {
    row.error = messageOf(flat.ok() ? cyl.status() : flat.status());
    return row;
  }
  auto rig = testing::rigFromSimTruth((*flat)->rig_truth, 160.3, 190.0);
  if (!rig.ok()) {
    row.error = messageOf(rig.status());
    return row;
  }
  const calib::BoardSpec board{8, 8, 4.0};  // the scenes' 8×8 inner corners, 4 mm squares
  const auto& fs = (*flat)->shots[0];
  const auto& cs = (*cyl)->shots[0];
  if (auto mf = metrology::triangulateBoardCorners(fs.image, *rig, board); mf.ok()) {
    if (auto plane = metrology::fitPlane(testing::pointsOf(*mf)); plane.ok()) row.plane_rms = plane->rms_mm;
    row.corner_err = testing::cornerErrors(*mf, fs.truth).mean_mm;
  }
  if (auto mc = metrology::triangulateBoardCorners(cs.image, *rig, board); mc.ok())
    if (auto cf = metrology::fitCylinder(testing::pointsOf(*mc)); cf.ok())
      row.diameter_err = cf->diameter_mm() - cs.truth["diameter_mm"].get<double>();
  auto rec = recon::Reconstructor::create(*rig, {});
  if (!rec.ok()) {
    row.error = messageOf(rec.status());
    return row;
  }
  for (auto [shot, out] : {std::pair{&fs, &row.flat}, std::pair{&cs, &row.cylinder}}) {
    auto r = (*rec)->reconstruct(shot->image);
    if (!r.ok()) {
      row.error = messageOf(r.status());
      return row;
    }
    *out = testing::surfaceErrors(r->cloud, *rig, *shot, shot->truth["object_id"].get<int>(),
                                  testing::trueSurfaceDistance(shot->truth));
  }
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  // Where the render cache lives and which sources key it (as tests/support/test_main.cpp does).
  ::setenv("MVHSI_SOURCE_DIR", MVHSI_BENCH_SOURCE_DIR, 0);
  ::setenv("MVHSI_BUILD_DIR", MVHSI_BENCH_BUILD_DIR, 0);
  const char* only = nullptr;
  std::map<std::string, std::string> extra;
  for (int i = 1; i < argc; ++i) {
    const char* eq = i + 1 < argc ? std::strchr(argv[i + 1], '=') : nullptr;
    if (std::strcmp(argv[i], "--only") == 0 && i + 1 < argc) {
      only = argv[++i];
    } else if (std::strcmp(argv[i], "--set") == 0 && eq) {
      extra[std::string(argv[i + 1], static_cast<size_t>(eq - argv[i + 1]))] = eq + 1;
      ++i;
    } else {
      std::fprintf(stderr, "usage: %s [--only NAME [--set KEY=VALUE]…]\n", argv[0]);
      return 2;
    }
  }
  std::vector<Config> configs = {
      {"clean", "the issue's clean renders: noise ~1.5 DN, vignetting, grain", {}},
      {"defocus", "thin-lens defocus, f/8, focus 170.3 mm", {{"dslr.defocus", "true"}}},
      {"lens_blur", "lens aberration blur σ 0.5 px", {{"dslr.lens_blur_px", "0.5"}}},
      {"defocus_lens_blur",
       "defocus + lens blur σ 0.5 px",
       {{"dslr.defocus", "true"}, {"dslr.lens_blur_px", "0.5"}}},
      {"diffraction", "diffraction (Airy, f/8)", {{"dslr.diffraction", "true"}}},
      {"specular", "specular highlights", {{"realism.specular", "true"}}},
      {"noise_x3", "3× the read noise (24 e⁻)", {{"dslr.read_noise_e", "24"}}},
      {"bayer", "RGGB mosaic + bilinear demosaic", {{"dslr.bayer", "true"}}},
      {"defaults", "every effect at its default (the daemon's renders)", {}, true},
      {"defaults_bayer", "defaults + Bayer", {{"dslr.bayer", "true"}}, true},
  };
  for (auto& c : configs)
    for (const auto& [k, v] : extra) c.params[k] = v;
  std::printf(
      "| renders | effect | corner plane RMS mm | corner 3-D error mm | corner Ø error mm | dense flat "
      "coverage "
      "| flat RMS best 95 %% mm | dense cylinder coverage | cylinder RMS best 95 %% mm |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  int failures = 0;
  for (const auto& c : configs) {
    if (only && std::strcmp(only, c.name) != 0) continue;
    std::fprintf(stderr, "recon_realism: %s …\n", c.name);
    const Row r = measure(c);
    if (!r.error.empty()) {
      std::printf("| %s | %s | error: %s |\n", c.name, c.effect, r.error.c_str());
      ++failures;
      continue;
    }
    std::printf("| %s | %s | %.4f | %.4f | %+.4f | %.3f | %.4f | %.3f | %.4f |\n", c.name, c.effect,
                r.plane_rms, r.corner_err, r.diameter_err, r.flat.coverage, r.flat.rms_best95_mm,
                r.cylinder.coverage, r.cylinder.rms_best95_mm);
    std::fflush(stdout);
  }
  return failures ? 1 : 0;
}
