// SPDX-License-Identifier: Apache-2.0
// The wound model rendered by the simulated rig with its per-pixel StO2 truth, fitted by the product's
// oximetry, and the figures that score a shown StO2 map against that truth: per-pixel and patch RMSE, and the
// 10–90 % width of the wound edge (bench/oximetry/sto2_map_report and tests/core/oximetry).
#pragma once

#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <string>

#include "core/base/status.h"
#include "core/oximetry/oximetry_run.h"

namespace mvhsi::testing {

struct Sto2Scene {
  std::filesystem::path shot;  // the capture directory
  oximetry::OximetryRun run;   // the product's fit of it (default options)
  cv::Mat truth_sto2;          // CV_32FC1, NaN where not tissue
  cv::Mat truth_object;        // CV_8UC1 object ids (0 none)
  double pixel_mm = 0.0;       // CCD footprint on the tissue, from the truth's 3-D points
  double skin_sto2 = 0.0, wound_sto2 = 0.0;
};

// Renders the wound_model scene into `dir` (DSLR at 1/4 size: only the CCD is used; the CCD at 1/ccd_div
// with the pitch scaled, so the footprint per pixel grows by ccd_div) unless `dir` already holds a render,
// then runs oximetry on its shot.
StatusOr<Sto2Scene> woundScene(const std::filesystem::path& dir, int ccd_div,
                               const std::map<std::string, std::string>& extra = {});

struct MapScore {
  long long pixels = 0;        // scored pixels: shown (finite) and tissue in the truth
  double rmse_pp = 0.0;        // per pixel
  double patch_rmse_pp = 0.0;  // median of each patch against the truth's mean, patches of patch_px²
  int patches = 0;
  double edge_width_mm = 0.0;  // 10–90 % width of the wound edge (profile averaged along the rim)
  double truth_edge_width_mm = 0.0;
  long long background_shown = 0;  // truth background pixels that got a StO2 value
};

// `shown` CV_32FC1 (NaN = not shown), smoothed with `sigma_mm` (0 = per pixel). Patches: patch_px × patch_px
// tiles with ≥ 90 % shown tissue pixels and all of them away from the wound edge (truth within 1 pp of skin
// or wound).
MapScore scoreMap(const Sto2Scene& scene, const cv::Mat& shown, double sigma_mm, int patch_px = 16);

// 10–90 % width (mm) of the edge profile of `map` across the wound rim: the profile is averaged in ½-pixel
// bins of signed distance from the truth's midpoint contour over the whole rim, and its 0 and 100 % levels
// are its means from `level_from_mm` to 0.5 mm beyond on either side. The scores use 0.5 mm + 3σ: clear of
// the truth's own transition (~0.6 mm) and of the kernel, and close enough that the oximetry's slow bias on
// the crater wall (a ramp over the wound's outer 3 mm) does not count as blur.
double edgeWidthMm(const Sto2Scene& scene, const cv::Mat& map, double level_from_mm);

}  // namespace mvhsi::testing
