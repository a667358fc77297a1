// SPDX-License-Identifier: Apache-2.0
// Issue 5's accuracy figure without the circularity of docs/oximetry.md §5.3: StO2 over a 0–100 % sweep of
// skin-like patches whose reflectance comes from the simulator's tissue model (sim/spectral_model.h), through
// the rig's real band weights (halogen × LCTF × CCD QE, or the OL490 band × QE: SpectralRenderer's own
// integration grid) at the rig's photon-limited SNR, fitted and calibrated exactly as `mvhsi oximetry` does.
//
// The tissue is outside the calibration curve's prior on purpose: skin µs′(500) ≈ 46 cm⁻¹ with b = 1.421
// (Jacques 2013, Phys. Med. Biol. 58:R37, Table 2 "skin") scaled ×0.75–1.3, Jacques' λ-dependent bloodless-
// dermis background, an epidermis with 0–4 % melanosomes, tHb 25–100 µM. It is computed with two forward
// models, neither of them the calibration's (δ-P1, core/oximetry/calibration.h): `monte-carlo` (white photon
// Monte Carlo of radiative transport, g = 0.9, Fresnel boundary: sim/tissue_mc.h, the rig's default), sharing
// no code or approximation with the calibration beyond the Prahl ε table, the µs′ power law and a typical
// tissue g; and `diffusion` (Farrell 1992, the curve the calibration used before δ-P1).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/oximetry/calibration.h"
#include "core/oximetry/oximetry.h"
#include "core/spectral/extinction.h"
#include "sim/spectral_model.h"
#include "tests/core/support/skin_patches.h"

namespace mvhsi::oximetry {
namespace {

using mvhsi::testing::SkinPassband;
using mvhsi::testing::SkinSweepOptions;
using mvhsi::testing::SkinSweepResult;

const char* modelName(sim::ReflectanceModel m) {
  return m == sim::ReflectanceModel::MonteCarlo ? "monte-carlo" : "diffusion";
}

TEST(MismatchedTissueModel, McCurveIsAPhysicalReflectance) {
  // The stored Monte Carlo curve: 1 − R small at weak absorption, monotone falling, below diffusion theory
  // where µa is not ≪ µs′ (diffusion overestimates R there: Farrell et al. 1992, Fig. 5).
  for (double n : {1.33, 1.40}) {
    const sim::McReflectance mc(n);
    ASSERT_TRUE(mc.ok()) << n;
    double prev = 2.0;
    for (double q = sim::kMcQMin; q <= 0.9; q += 0.01) {
      const double r = mc(q);
      EXPECT_LT(r, prev) << "q " << q;
      prev = r;
    }
    const double a = sim::mismatchA(n);
    EXPECT_NEAR(mc(0.1), sim::farrellReflectance(0.01, 0.99, a), 0.03);  // µa/µs′ 0.01: within 5 %
    EXPECT_LT(mc(0.6), 0.8 * sim::farrellReflectance(0.36, 0.64, a));    // µa/µs′ 0.56
  }
  EXPECT_FALSE(sim::McReflectance(1.5).ok());
}

// Why the calibration's forward model is δ-P1 (docs/oximetry.md §5.5): against the transport solution (the
// stored Monte Carlo curve, n = 1.40), δ-P1 stays within 6 % (4.8 % measured) up to µa/µs′ = 0.25, the
// strongest absorption skin reaches in the Q bands (tHb 100 µM at 540–576 nm), where diffusion theory is
// 25–35 % high — the error that compresses a diffusion-calibrated StO2 at the top. A calibration g of 0.8
// instead of the Monte Carlo's 0.9 moves δ-P1 by < 2 %, so the agreement is not a shared parameter.
TEST(MismatchedTissueModel, DeltaP1FollowsTransportWhereDiffusionTheoryFails) {
  const sim::McReflectance mc(1.40);
  ASSERT_TRUE(mc.ok());
  double worst_p1 = 0, worst_farrell_at_02 = 0;
  for (double ratio = 0.005; ratio <= 0.25 + 1e-9; ratio *= 1.2) {
    const double q = std::sqrt(ratio / (1.0 + ratio));
    const double r_mc = mc(q);
    for (double g : {0.8, 0.9}) {
      worst_p1 = std::max(worst_p1, std::abs(deltaP1Reflectance(ratio * 20.0, 20.0, 1.40, g) / r_mc - 1.0));
    }
    if (ratio >= 0.2)
      worst_farrell_at_02 =
          std::max(worst_farrell_at_02, diffuseReflectance(ratio * 20.0, 20.0, 1.40) / r_mc - 1.0);
  }
  std::printf(
      "R vs Monte Carlo, µa/µs′ 0.005–0.25: δ-P1 worst %.1f %%; diffusion theory at ≥ 0.2: +%.1f %%\n",
      100 * worst_p1, 100 * worst_farrell_at_02);
  EXPECT_LT(worst_p1, 0.06);
  EXPECT_GT(worst_farrell_at_02, 0.2);
}

TEST(MismatchedTissueModel, StoredMcTableMatchesAFreshRun) {
  // A fresh, smaller run of the generator's Monte Carlo agrees with the stored table within its statistics
  // (4 standard errors of the fresh run; the stored table's own error is ~3× smaller).
  std::vector<double> q;
  std::vector<int> idx;
  for (int j = 8; j < sim::kMcNodes; j += 8) {
    q.push_back(sim::mcNodeQ(j));
    idx.push_back(j);
  }
  const auto fresh = sim::whiteMonteCarlo(q, 1.40, 0.9, 5000, 12345);
  const auto* table = sim::mcTable(1.40);
  ASSERT_NE(table, nullptr);
  for (size_t i = 0; i < q.size(); ++i) {
    EXPECT_NEAR(fresh.r[i], (*table)[size_t(idx[i])], 4.0 * fresh.se[i] + 1e-4) << "q " << q[i];
  }
}

// The figure: patch-median StO2 RMSE, calibrated and uncalibrated, per forward model and passband.
// Goal: ≤ 3 pp with the LCTF passband, calibrated — asserted under both tissue models, neither of
// which is the calibration's. Noise contributes ≈ 1.25·σ_px/√1024 ≈ 0.5 pp to a patch median (σ_px ≈ 12 pp),
// so the figure measures the calibration's systematic error.
TEST(MismatchedTissueModel, Sto2RmseOfSkinPatchesForBothPassbands) {
  const auto table = spectral::ExtinctionTable::prahl();
  for (const SkinPassband& pb : {SkinPassband{"lctf", true, 7.0}, SkinPassband{"ol490", false, 2.0}}) {
    const auto& bands = mvhsi::testing::skinSweepBands();
    auto model = OximetryModel::create(bands, std::vector<double>(bands.size(), pb.fwhm_nm), table);
    ASSERT_TRUE(model.ok()) << model.status();
    auto single = Sto2Calibration::diffusion(*model, table);
    ASSERT_TRUE(single.ok()) << single.status();
    auto cond = Sto2Calibration::conditioned(*model, table);
    ASSERT_TRUE(cond.ok()) << cond.status();
    double rmse[2][2] = {};  // [conditioned][monte-carlo]
    for (const Sto2Calibration* cal : {&*single, &*cond}) {
      for (auto rm : {sim::ReflectanceModel::Diffusion, sim::ReflectanceModel::MonteCarlo}) {
        std::printf("  %s, %s calibration, tissue model %s:\n", pb.name.c_str(), cal->name().c_str(),
                    modelName(rm));
        SkinSweepOptions opt;
        opt.tissue = rm;
        opt.passband = pb;
        const SkinSweepResult r = mvhsi::testing::sweepSkinPatches(opt, *model, *cal, table);
        EXPECT_EQ(r.patches, 21 * 6) << "fewer than half the pixels of some patch fitted";
        std::printf("    mean calibrated error (pp) at StO2 0, 10, …, 100 %%:%s\n", r.bias_by_sto2.c_str());
        std::printf(
            "StO2 RMSE %s / %s / %s calibration (%d patches): calibrated %.2f pp (worst %.2f), "
            "uncalibrated %.2f pp, per pixel calibrated %.2f pp\n",
            pb.name.c_str(), modelName(rm), cal->name().c_str(), r.patches, 100 * r.patch_cal,
            100 * r.worst_patch_cal, 100 * r.patch_raw, 100 * r.pixel_cal);
        RecordProperty(
            pb.name + "_" + modelName(rm) + "_" + cal->name(),
            fmt::format("calibrated {:.2f} pp raw {:.2f} pp", 100 * r.patch_cal, 100 * r.patch_raw));
        rmse[cal->isConditioned()][rm == sim::ReflectanceModel::MonteCarlo] = r.patch_cal;
        // Physics: the three forward models agree on the path-length compression where µa ≪ µs′ (within 2 %
        // for µa/µs′ ≤ 0.04) and part only where µa/µs′ > 0.1, at the Q-band peaks for the more absorbing
        // patches: the conditioned calibration must remove at least half of the Beer–Lambert estimate's error
        // under either. The single median curve need not (it ignores the blood content, §5.4).
        if (cal->isConditioned()) {
          EXPECT_LE(r.patch_cal, 0.5 * r.patch_raw) << pb.name << " " << modelName(rm) << " " << cal->name();
          // Issue 5's goal with the LCTF, skin outside the prior (µs′, b, λ-dependent background, melanin).
          if (pb.lctf) {
            EXPECT_LE(r.patch_cal, 0.03) << "goal: ≤ 3 pp, " << pb.name << ", " << modelName(rm);
          }
        }
      }
    }
    // Conditioning on the fitted c·L must help under both tissue models, not only under its own.
    EXPECT_LT(rmse[1][0], rmse[0][0]) << pb.name << " diffusion tissue";
    EXPECT_LT(rmse[1][1], rmse[0][1]) << pb.name << " Monte Carlo tissue";
  }
}

}  // namespace
}  // namespace mvhsi::oximetry
