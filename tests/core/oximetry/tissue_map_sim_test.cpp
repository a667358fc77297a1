// SPDX-License-Identifier: Apache-2.0
// The shown StO2 map on the simulated wound model (the rig's optics and photon noise, CCD at half
// resolution, so ~0.14 mm per pixel on the tissue) against the simulator's per-pixel truth: the mask keeps
// the tissue and drops the background, and the regularised map beats the per-pixel one by what the Gaussian
// predicts without blurring the wound edge more than the kernel does.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/oximetry/tissue_map.h"
#include "tests/core/spectral/temp_dir.h"
#include "tests/core/support/sto2_map_scene.h"

namespace mvhsi::oximetry {
namespace {

TEST(TissueMapOnTheSimulatedRig, MaskRegularisationAndEdge) {
  mvhsi::testing::TempDir tmp;
  auto scene = mvhsi::testing::woundScene(tmp.path() / "render", 2);
  ASSERT_TRUE(scene.ok()) << scene.status();
  const OximetryRun& run = scene->run;
  ASSERT_FALSE(run.mask.empty());
  const cv::Mat& truth = scene->truth_sto2;

  // Mask: ≤ 1 % of the tissue lost; no background pixel further than 2 px from the tissue shown (nearer,
  // the optics blur mixes tissue into the pixel: CCD lens σ 0.4 px plus defocus).
  cv::Mat tissue = cv::Mat::zeros(truth.size(), CV_8UC1);
  for (int y = 0; y < truth.rows; ++y)
    for (int x = 0; x < truth.cols; ++x) tissue.at<uint8_t>(y, x) = std::isfinite(truth.at<float>(y, x));
  cv::Mat near;
  cv::dilate(tissue, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  long long tissue_px = 0, tissue_kept = 0, far_background = 0, far_shown = 0;
  for (int y = 0; y < truth.rows; ++y) {
    for (int x = 0; x < truth.cols; ++x) {
      const bool kept = run.mask.at<uint8_t>(y, x) == static_cast<uint8_t>(MaskReason::kTissue);
      if (tissue.at<uint8_t>(y, x)) {
        ++tissue_px;
        tissue_kept += kept;
      } else if (!near.at<uint8_t>(y, x)) {
        ++far_background;
        far_shown += std::isfinite(run.shown.sto2.at<float>(y, x));
      }
    }
  }
  ASSERT_GT(far_background, 10000);
  EXPECT_EQ(far_shown, 0);
  EXPECT_GE(tissue_kept, 0.99 * tissue_px);

  // Noise: per pixel the map's error is a systematic part (the patch-median RMSE: calibration, crater
  // geometry) and white noise; the Gaussian divides the noise by 2√π σ_px. Allow 25 % over that prediction
  // (the NNLS clipping and the calibration's curvature make the noise slightly non-additive).
  const double sigma_mm = run.shown.sigma_mm;
  const double sigma_px = sigma_mm / scene->pixel_mm;
  const cv::Mat raw = regulariseSto2(run.maps.sto2, run.mask, 0.0);
  const cv::Mat shown = regulariseSto2(run.maps.sto2, run.mask, sigma_px);
  const auto raw_score = mvhsi::testing::scoreMap(*scene, raw, 0.0);
  const auto reg_score = mvhsi::testing::scoreMap(*scene, shown, sigma_mm);
  RecordProperty(
      "raw", fmt::format("RMSE {:.2f} pp, patch {:.2f} pp, edge {:.3f} mm (truth {:.3f})", raw_score.rmse_pp,
                         raw_score.patch_rmse_pp, raw_score.edge_width_mm, raw_score.truth_edge_width_mm));
  RecordProperty(
      "regularised",
      fmt::format("sigma {:.2f} mm = {:.2f} px: RMSE {:.2f} pp, patch {:.2f} pp, edge "
                  "{:.3f} mm",
                  sigma_mm, sigma_px, reg_score.rmse_pp, reg_score.patch_rmse_pp, reg_score.edge_width_mm));
  const double floor = raw_score.patch_rmse_pp;
  const double noise = std::sqrt(std::max(0.0, raw_score.rmse_pp * raw_score.rmse_pp - floor * floor));
  const double predicted = std::hypot(floor, noise / (2.0 * std::sqrt(M_PI) * sigma_px));
  EXPECT_LT(reg_score.rmse_pp, raw_score.rmse_pp);
  EXPECT_LE(reg_score.rmse_pp, 1.25 * predicted) << "predicted " << predicted;
  // The patch medians (≥ 2 mm patches) barely move: smoothing may not bias the map by more than 1 pp.
  EXPECT_NEAR(reg_score.patch_rmse_pp, raw_score.patch_rmse_pp, 1.0);
  EXPECT_EQ(reg_score.background_shown, raw_score.background_shown);

  // Edge: the per-pixel map's rim is no wider than the truth's transition plus the optics (≤ 2 px in
  // quadrature); smoothing widens it by the Gaussian's 2.563 σ in quadrature, ±20 %, never narrows it.
  const double optics_mm = 2.0 * scene->pixel_mm;
  EXPECT_LE(raw_score.edge_width_mm, std::hypot(raw_score.truth_edge_width_mm, optics_mm));
  const double expected = std::hypot(raw_score.edge_width_mm, 2.563 * sigma_mm);
  EXPECT_GE(reg_score.edge_width_mm, raw_score.edge_width_mm);
  EXPECT_NEAR(reg_score.edge_width_mm, expected, 0.2 * expected);
}

}  // namespace
}  // namespace mvhsi::oximetry
