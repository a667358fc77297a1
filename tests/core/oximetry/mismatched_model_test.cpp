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
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "core/oximetry/calibration.h"
#include "core/oximetry/oximetry.h"
#include "core/spectral/extinction.h"
#include "sim/random.h"
#include "sim/rig.h"
#include "sim/spectral_model.h"
#include "sim/spectral_renderer.h"

namespace mvhsi::oximetry {
namespace {

const std::vector<double> kBands = {520, 540, 560, 576, 600};

struct Passband {
  std::string name;
  bool lctf;
  double fwhm_nm;
};

// The rig's quadrature rule for one band, exactly as `mvhsi sim render` builds its requests.
sim::SpectralGrid bandGrid(const Passband& pb, double nm, const sim::CcdConfig& ccd) {
  sim::SpectralFrameRequest req;
  if (pb.lctf) {
    req.illumination = sim::SampledSpectrum::halogen(3100.0);
    req.filter = sim::FilterBand{nm, pb.fwhm_nm, sim::lctfPeakTransmission(nm)};
  } else {
    req.illumination = sim::SampledSpectrum::band(nm, pb.fwhm_nm);
  }
  req.step_nm = 0.5;
  return sim::SpectralRenderer::integrationGrid(req, ccd);
}

struct Tissue {
  double thb_uM, scatter, melanin;
};

// The patch population: each StO2 step gets 6 tissues cycling through the lists with co-prime strides, so every
// tHb, scatter and melanin value meets every StO2 region.
std::vector<Tissue> tissuesFor(int step) {
  static const double thb[] = {25, 45, 70, 100};
  static const double scatter[] = {0.75, 1.0, 1.3};
  static const double melanin[] = {0.0, 0.02, 0.04};
  std::vector<Tissue> t;
  for (int d = 0; d < 6; ++d) t.push_back({thb[(step + d) % 4], scatter[(step + 2 * d) % 3], melanin[(step * 2 + d) % 3]});
  return t;
}

struct SweepResult {
  double patch_cal = 0, patch_raw = 0;  // RMSE of patch medians, fraction
  double pixel_cal = 0;                 // per-pixel RMSE, calibrated
  double worst_patch_cal = 0;           // largest |error| of a calibrated patch median
  int patches = 0;
};

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// 21 StO2 steps (0, 5, …, 100 %) × 6 tissues, 32×32-pixel patches (median), every pixel with its own shot and
// read noise in the sample frame and the white frame at the simulator's auto exposure (white at 70 % of full
// well), dark subtracted exactly. Reflectance = r̄_W · (I − D)/(W − D) with the white's band-averaged
// reflectance, as the calibration with a certified white does.
SweepResult sweep(sim::ReflectanceModel rm, const Passband& pb, const OximetryModel& model,
                  const Sto2Calibration& cal, const spectral::ExtinctionTable& table, bool print) {
  const sim::CcdConfig ccd;
  std::vector<sim::SpectralGrid> grids;
  std::vector<double> white_rate, white_r;
  for (double nm : kBands) {
    grids.push_back(bandGrid(pb, nm, ccd));
    double w = 0, ws = 0;
    for (size_t k = 0; k < grids.back().nm.size(); ++k) {
      w += grids.back().weight[k];
      ws += grids.back().weight[k] * sim::spectralonReflectance(grids.back().nm[k]);
    }
    white_rate.push_back(ws);
    white_r.push_back(ws / w);
  }
  constexpr int kPixels = 32 * 32;
  const double white_e = 0.7 * ccd.full_well_e;
  SweepResult res;
  double se_pc = 0, se_pr = 0, se_px = 0;
  long n_px = 0;
  uint64_t key = 0;
  std::string bias_line;
  for (int step = 0; step <= 20; ++step) {
    const double S = step / 20.0;
    double bias = 0;
    for (const Tissue& t : tissuesFor(step)) {
      sim::TissueOptics optics;  // skin (Jacques 2013) with the bloodless-dermis background
      optics.reflectance = rm;
      optics.mus_prime_500_per_cm = 46.0;
      optics.mus_power = 1.421;
      optics.melanin_fraction = t.melanin;
      optics.refractive_index = 1.4;
      optics.bloodless_baseline = true;
      const sim::TissueModel tm(table, optics);
      std::vector<double> e(kBands.size());
      for (size_t b = 0; b < kBands.size(); ++b) {
        const sim::TissueBand band(tm, grids[b]);
        e[b] = white_e * band.integrate(sim::TissueState{S, t.thb_uM, t.scatter}) / white_rate[b];
      }
      std::vector<double> cal_v, raw_v;
      std::vector<double> R(kBands.size());
      for (int i = 0; i < kPixels; ++i) {
        for (size_t b = 0; b < kBands.size(); ++b) {
          double z[4];
          sim::normalPair(sim::hashKey(7, key, 0), &z[0], &z[1]);
          sim::normalPair(sim::hashKey(7, key, 1), &z[2], &z[3]);
          ++key;
          const double I = e[b] + std::sqrt(e[b]) * z[0] + ccd.read_noise_e * z[1];
          const double W = white_e + std::sqrt(white_e) * z[2] + ccd.read_noise_e * z[3];
          R[b] = white_r[b] * I / W;
        }
        const auto fit = model.fitReflectance(R.data());
        if (!fit.valid) continue;
        const double c = cal.apply(fit.sto2, fit.thb);
        cal_v.push_back(c);
        raw_v.push_back(fit.sto2);
        se_px += (c - S) * (c - S);
        ++n_px;
      }
      if (cal_v.size() < kPixels / 2) {
        ADD_FAILURE() << "fewer than half the pixels fitted at StO2 " << S;
        continue;
      }
      const double mc = median(cal_v), mr = median(raw_v);
      se_pc += (mc - S) * (mc - S);
      se_pr += (mr - S) * (mr - S);
      res.worst_patch_cal = std::max(res.worst_patch_cal, std::abs(mc - S));
      bias += (mc - S) / 6.0;
      ++res.patches;
      if (print && (step % 5 == 0)) {
        std::printf("    S %.2f tHb %5.1f scatter %.2f melanin %.2f: calibrated %.3f raw %.3f\n", S, t.thb_uM,
                    t.scatter, t.melanin, mc, mr);
      }
    }
    if (step % 2 == 0) bias_line += fmt::format(" {:+.1f}", 100 * bias);
  }
  std::printf("    mean calibrated error (pp) at StO2 0, 10, …, 100 %%:%s\n", bias_line.c_str());
  res.patch_cal = std::sqrt(se_pc / res.patches);
  res.patch_raw = std::sqrt(se_pr / res.patches);
  res.pixel_cal = std::sqrt(se_px / std::max(1L, n_px));
  return res;
}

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
    EXPECT_NEAR(mc(0.1), sim::farrellReflectance(0.01, 0.99, a), 0.03);       // µa/µs′ 0.01: within 5 %
    EXPECT_LT(mc(0.6), 0.8 * sim::farrellReflectance(0.36, 0.64, a));        // µa/µs′ 0.56
  }
  EXPECT_FALSE(sim::McReflectance(1.5).ok());
}

// Why the calibration's forward model is δ-P1 (docs/oximetry.md §5.5): against the transport solution (the
// stored Monte Carlo curve, n = 1.40), δ-P1 stays within 6 % (4.8 % measured) up to µa/µs′ = 0.25, the strongest absorption
// skin reaches in the Q bands (tHb 100 µM at 540–576 nm), where diffusion theory is 25–35 % high — the
// error that compresses a diffusion-calibrated StO2 at the top. A calibration g of 0.8 instead of the
// Monte Carlo's 0.9 moves δ-P1 by < 2 %, so the agreement is not a shared parameter.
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
    if (ratio >= 0.2) worst_farrell_at_02 = std::max(worst_farrell_at_02, diffuseReflectance(ratio * 20.0, 20.0, 1.40) / r_mc - 1.0);
  }
  std::printf("R vs Monte Carlo, µa/µs′ 0.005–0.25: δ-P1 worst %.1f %%; diffusion theory at ≥ 0.2: +%.1f %%\n",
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
// Goal (issue 5): ≤ 3 pp with the LCTF passband, calibrated — asserted under both tissue models, neither of
// which is the calibration's. Noise contributes ≈ 1.25·σ_px/√1024 ≈ 0.5 pp to a patch median (σ_px ≈ 12 pp),
// so the figure measures the calibration's systematic error.
TEST(MismatchedTissueModel, Sto2RmseOfSkinPatchesForBothPassbands) {
  const auto table = spectral::ExtinctionTable::prahl();
  for (const Passband& pb : {Passband{"lctf", true, 7.0}, Passband{"ol490", false, 2.0}}) {
    auto model = OximetryModel::create(kBands, std::vector<double>(kBands.size(), pb.fwhm_nm), table);
    ASSERT_TRUE(model.ok()) << model.status();
    auto single = Sto2Calibration::diffusion(*model, table);
    ASSERT_TRUE(single.ok()) << single.status();
    auto cond = Sto2Calibration::conditioned(*model, table);
    ASSERT_TRUE(cond.ok()) << cond.status();
    double rmse[2][2] = {};  // [conditioned][monte-carlo]
    for (const Sto2Calibration* cal : {&*single, &*cond}) {
      for (auto rm : {sim::ReflectanceModel::Diffusion, sim::ReflectanceModel::MonteCarlo}) {
        std::printf("  %s, %s calibration, tissue model %s:\n", pb.name.c_str(), cal->name().c_str(), modelName(rm));
        const SweepResult r = sweep(rm, pb, *model, *cal, table, false);
        std::printf("StO2 RMSE %s / %s / %s calibration (%d patches): calibrated %.2f pp (worst %.2f), "
                    "uncalibrated %.2f pp, per pixel calibrated %.2f pp\n",
                    pb.name.c_str(), modelName(rm), cal->name().c_str(), r.patches, 100 * r.patch_cal,
                    100 * r.worst_patch_cal, 100 * r.patch_raw, 100 * r.pixel_cal);
        RecordProperty(pb.name + "_" + modelName(rm) + "_" + cal->name(),
                       fmt::format("calibrated {:.2f} pp raw {:.2f} pp", 100 * r.patch_cal, 100 * r.patch_raw));
        EXPECT_EQ(r.patches, 21 * 6);
        rmse[cal->isConditioned()][rm == sim::ReflectanceModel::MonteCarlo] = r.patch_cal;
        // Physics: the three forward models agree on the path-length compression where µa ≪ µs′ (within 2 %
        // for µa/µs′ ≤ 0.04) and part only where µa/µs′ > 0.1, at the Q-band peaks for the more absorbing
        // patches: the conditioned calibration must remove at least half of the Beer–Lambert estimate's error
        // under either. The single median curve need not (it ignores the blood content, §5.4).
        if (cal->isConditioned()) {
          EXPECT_LE(r.patch_cal, 0.5 * r.patch_raw) << pb.name << " " << modelName(rm) << " " << cal->name();
          // Issue 5's goal with the LCTF, skin outside the prior (µs′, b, λ-dependent background, melanin).
          if (pb.lctf) {
            EXPECT_LE(r.patch_cal, 0.03) << "issue 5 goal: ≤ 3 pp, " << pb.name << ", " << modelName(rm);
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
