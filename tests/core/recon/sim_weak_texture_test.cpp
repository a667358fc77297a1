// SPDX-License-Identifier: Apache-2.0
// What the reconstruction calls matched must hold no gross outliers, also on weakly textured targets (issue
// 20): the simulated rig's boards with the paper grain off (printed squares and ~1.5 DN sensor noise: texture
// only at the squares' edges, repeating every square, running along the epipolar lines of two of the four
// pairs) and the wound model (skin texture blurred by sub-surface scattering, the dome's rim over the base).
// Measured with the calibrated rig against the scenes' true surfaces, by the shared report code
// (tests/core/support/matched_errors.h, also bench/recon/recon_slope_report).
//
// Tolerances. One pair's depth per pixel of disparity is w = z²/(f·B) = 170²/(3273·70) = 0.126 mm. A match
// the reconstruction keeps is located to √(σ_d² + b²) ≤ 0.25 px, noise and a lone feature's offset bias
// (recon/match_precision.h), lies on the surface of its matched neighbours and, on several pairs,
// agrees with the others within the fusion's 1 px; a single pair's match is kept only where the multi-pair
// surface or the visibility argument confirms it within that pixel (recon/single_pair.h). So a matched
// point's depth is within about 1 px (0.13 mm along the ray, less along the surface normal, which is what is
// measured) of the truth unless a rule let a wrong match through:
//   * none beyond 0.5 mm (4 px of disparity, 16 σ_d): such a point is a wrong match, never noise;
//   * p99 ≤ 0.10 mm (0.8 px, 3.2 σ_d of a single pair, more for fused points): the precision the rules admit;
//   * flat board RMS ≤ 0.03 mm: most matched points there are fused from ≥ 2 pairs at σ_d ≈ 0.1 px, i.e.
//     ≈ 0.01 mm, plus the window-model error of windows on the squares' edges (≈ 0.02 mm).
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <string>

#include "core/recon/reconstructor.h"
#include "tests/core/support/matched_errors.h"
#include "tests/core/support/sim_calibration.h"
#include "tests/core/support/sim_support.h"

namespace mvhsi {
namespace {

struct WeakTextureCase {
  const char* name;
  const char* scene;
  bool grain;
  double max_rms_mm;  // 0 = no RMS bar
};

class WeakTexture : public ::testing::TestWithParam<WeakTextureCase> {};

TEST_P(WeakTexture, MatchedPointsHaveNoGrossOutliers) {
  const WeakTextureCase& c = GetParam();
  auto rig = mvhsi::testing::calibratedSimRig();
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto params = mvhsi::testing::cleanParams();
  if (!c.grain) params["realism.paper_grain"] = "false";
  auto scene = mvhsi::testing::renderSimScene(c.scene, params, true);
  ASSERT_TRUE(scene.ok()) << scene.status();
  const auto& shot = (*scene)->shots[0];
  auto rec = recon::Reconstructor::create(*rig, {});
  ASSERT_TRUE(rec.ok()) << rec.status();
  auto r = (*rec)->reconstruct(shot.image);
  ASSERT_TRUE(r.ok()) << r.status();
  const auto truth = mvhsi::testing::truthSurface(*rig, shot);
  const auto e = mvhsi::testing::provenanceErrors(r->cloud, truth);
  const auto& m = e.matched_err;
  std::printf(
      "%s: region %d px, matched share %.3f, filled share %.3f; matched RMS %.4f mm, p99 %.4f mm, worst %.4f "
      "mm, "
      "%d beyond 0.1 mm, %d beyond 0.5 mm; filled RMS %.4f mm; single-pair points %d (%d judged by the "
      "surface, "
      "%d kept by visibility, %d removed), removed across depth jumps %d, at silhouettes %d\n",
      c.name, e.region, e.matchedShare(), e.filledShare(), m.rms_mm, m.p99_mm, m.max_mm, m.over_0p1,
      m.over_0p5, e.filled_err.rms_mm, r->single_pair.candidates, r->single_pair.by_surface,
      r->single_pair.kept_visible, r->single_pair.removed, r->jump_points, r->silhouette_points);
  ASSERT_GT(m.n, 10000) << "too little matched to judge";
  EXPECT_LE(m.p99_mm, 0.10);
  EXPECT_EQ(m.over_0p5, 0) << "worst " << m.max_mm << " mm";
  if (c.max_rms_mm > 0) {
    EXPECT_LE(m.rms_mm, c.max_rms_mm);
  }
}

INSTANTIATE_TEST_SUITE_P(
    SimAcceptance, WeakTexture,
    ::testing::Values(WeakTextureCase{"FlatBoardWithoutGrain", "checkerboard_flat", false, 0.03},
                      WeakTextureCase{"CylinderBoardWithoutGrain", "checkerboard_cylinder", false, 0},
                      WeakTextureCase{"WoundModel", "wound_model", true, 0}),
    [](const ::testing::TestParamInfo<WeakTextureCase>& info) { return info.param.name; });

}  // namespace
}  // namespace mvhsi
