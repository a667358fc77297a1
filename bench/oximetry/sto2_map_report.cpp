// SPDX-License-Identifier: Apache-2.0
// How smoothing the StO2 map trades noise for resolution, on the simulated rig (docs/oximetry.md §3.6): the
// wound model rendered at the rig's resolution and noise, fitted by the product, then for the per-pixel map
// and each kernel width the per-pixel and patch RMSE against the simulator's truth, the wound edge's 10–90 %
// width beside the truth's, and the time the smoothing takes; plus what the tissue mask removes, by truth.
// Run: build/bench/oximetry/sto2_map_report [render dir] [ccd divisor] (the render is made there once,
// ~15 s, and reused), or build/bench/oximetry/sto2_map_report CAPTURE_DIR [mm per pixel] for the mask's and
// the smoothing's time on a real capture.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/oximetry/tissue_map.h"
#include "tests/core/support/sto2_map_scene.h"

namespace {

using namespace mvhsi;

void printMask(const testing::Sto2Scene& s, const cv::Mat& mask) {
  std::vector<long long> tissue(oximetry::kMaskReasonCount, 0), background(oximetry::kMaskReasonCount, 0);
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      const int r = mask.at<uint8_t>(y, x);
      if (r >= oximetry::kMaskReasonCount) continue;
      (std::isfinite(s.truth_sto2.at<float>(y, x)) ? tissue : background)[r] += 1;
    }
  }
  std::printf("\n| mask reason | truth tissue px | truth background px |\n|---|---|---|\n");
  for (int r = 0; r < oximetry::kMaskReasonCount; ++r) {
    std::printf("| %s | %lld | %lld |\n",
                std::string(oximetry::maskReasonName(static_cast<oximetry::MaskReason>(r))).c_str(),
                tissue[r], background[r]);
  }
}

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return std::nan("");
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The quantities the mask thresholds, on truth tissue and truth background: where the thresholds sit.
void printCriteria(const testing::Sto2Scene& s) {
  const auto& run = s.run;
  std::vector<float> q[2][4];  // [tissue?][mean R, min/max R, THb, residual]
  for (int y = 0; y < s.truth_sto2.rows; ++y) {
    for (int x = 0; x < s.truth_sto2.cols; ++x) {
      float sum = 0.0f, lo = 1e9f, hi = -1e9f;
      for (int b : run.cube_bands) {
        const float r = run.reflectance.plane(b).at<float>(y, x);
        sum += r;
        lo = std::min(lo, r);
        hi = std::max(hi, r);
      }
      auto& t = q[std::isfinite(s.truth_sto2.at<float>(y, x)) ? 1 : 0];
      t[0].push_back(sum / run.cube_bands.size());
      t[1].push_back(hi > 0 ? lo / hi : 0.0f);
      t[2].push_back(std::isfinite(run.maps.thb.at<float>(y, x)) ? run.maps.thb.at<float>(y, x) : 0.0f);
      t[3].push_back(std::isfinite(run.maps.residual.at<float>(y, x)) ? run.maps.residual.at<float>(y, x)
                                                                      : 1.0f);
    }
  }
  const char* names[4] = {"mean reflectance", "min/max reflectance", "THb uM*cm", "relative residual"};
  std::printf("\n| quantity | truth | p0.1 | p1 | p50 | p99 | p99.9 |\n|---|---|---|---|---|---|---|\n");
  for (int k = 0; k < 4; ++k) {
    for (int t = 1; t >= 0; --t) {
      const auto& v = q[t][k];
      std::printf("| %s | %s | %.3g | %.3g | %.3g | %.3g | %.3g |\n", names[k], t ? "tissue" : "background",
                  percentile(v, 0.001), percentile(v, 0.01), percentile(v, 0.5), percentile(v, 0.99),
                  percentile(v, 0.999));
    }
  }
}

double bestMs(const std::function<void()>& f) {
  double best = 1e9;
  for (int rep = 0; rep < 7; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    best = std::min(best,
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return best;
}

// A real capture directory: only the time the mask and the smoothing take on it, at `pixel_mm`.
int timeCapture(const std::filesystem::path& capture, double pixel_mm) {
  oximetry::OximetryRequest req;
  req.cube = capture;
  auto run = oximetry::runOximetry(req, spectral::ExtinctionTable::prahl());
  if (!run.ok()) {
    std::fprintf(stderr, "%s\n", std::string(run.status().message()).c_str());
    return 1;
  }
  const oximetry::RegularisationOptions o;
  const double sigma_px = o.sigma_mm / pixel_mm;
  cv::Mat mask;
  const double mask_ms =
      bestMs([&] { mask = oximetry::tissueMask(run->maps, run->reflectance, run->cube_bands); });
  const double reg_ms = bestMs([&] { oximetry::regulariseSto2(run->maps.sto2, mask, sigma_px); });
  std::printf(
      "%s: %dx%d px, %d threads; tissueMask %.1f ms, regulariseSto2 (sigma %.2f mm = %.2f px) %.1f ms "
      "(best of 7)\n",
      capture.filename().string().c_str(), mask.cols, mask.rows, cv::getNumThreads(), mask_ms, o.sigma_mm,
      sigma_px, reg_ms);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path dir = argc > 1 ? argv[1] : "/tmp/mvhsi-sto2-map-report";
  if (std::filesystem::exists(dir / "manifest.json"))
    return timeCapture(dir, argc > 2 ? std::atof(argv[2]) : 0.0705);
  const int ccd_div = argc > 2 ? std::atoi(argv[2]) : 1;
  auto scene = testing::woundScene(dir, ccd_div);
  if (!scene.ok()) {
    std::fprintf(stderr, "%s\n", std::string(scene.status().message()).c_str());
    return 1;
  }
  const auto& run = scene->run;
  double mask_ms = 1e9;
  cv::Mat mask;
  for (int rep = 0; rep < 5; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    mask = oximetry::tissueMask(run.maps, run.reflectance, run.cube_bands);
    const auto t1 = std::chrono::steady_clock::now();
    mask_ms = std::min(mask_ms, std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::printf(
      "wound_model, CCD %dx%d, %.4f mm per pixel on the tissue (truth 3-D points); skin %.0f %%, "
      "wound bed %.0f %%\n",
      mask.cols, mask.rows, scene->pixel_mm, 100 * scene->skin_sto2, 100 * scene->wound_sto2);
  printCriteria(*scene);
  printMask(*scene, mask);
  std::printf("\ntissueMask: %.1f ms (best of 5)\n", mask_ms);

  std::printf(
      "\n| map | sigma mm | sigma px | RMSE per pixel pp | patch RMSE pp (patches) | edge 10-90 %% mm "
      "(truth) | background shown px | time ms |\n|---|---|---|---|---|---|---|---|\n");
  const testing::MapScore unmasked = testing::scoreMap(*scene, run.maps.sto2, 0.0);
  std::printf("| per pixel, unmasked | - | - | %.2f | %.2f (%d) | %.3f (%.3f) | %lld | - |\n",
              unmasked.rmse_pp, unmasked.patch_rmse_pp, unmasked.patches, unmasked.edge_width_mm,
              unmasked.truth_edge_width_mm, unmasked.background_shown);
  for (double sigma_mm : {0.0, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0}) {
    const double sigma_px = sigma_mm / scene->pixel_mm;
    double best_ms = 1e9;
    cv::Mat shown;
    for (int rep = 0; rep < 5; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      shown = oximetry::regulariseSto2(run.maps.sto2, mask, sigma_px);
      const auto t1 = std::chrono::steady_clock::now();
      best_ms = std::min(best_ms, std::chrono::duration<double, std::milli>(t1 - t0).count());
    }
    const testing::MapScore s = testing::scoreMap(*scene, shown, sigma_mm);
    std::printf("| %s | %.2f | %.1f | %.2f | %.2f (%d) | %.3f (%.3f) | %lld | %.1f |\n",
                sigma_mm > 0 ? "regularised" : "per pixel, masked", sigma_mm, sigma_px, s.rmse_pp,
                s.patch_rmse_pp, s.patches, s.edge_width_mm, s.truth_edge_width_mm, s.background_shown,
                sigma_mm > 0 ? best_ms : 0.0);
  }
  return 0;
}
