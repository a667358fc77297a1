// SPDX-License-Identifier: Apache-2.0
// The oximetry test plan (exact inversion with delta passbands, baseline, log base and path-length
// invariance, passband bias, predicted against Monte Carlo noise, edges, any band set; the spectral half is
// tests/core/spectral) and the accuracy goal, on an independent forward model (forward_model.h).
#include "core/oximetry/oximetry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "core/spectral/reflectance.h"
#include "tests/core/oximetry/forward_model.h"

namespace mvhsi::oximetry {
namespace {

using mvhsi::testing::ForwardModel;
using mvhsi::testing::TissueSample;
using ::testing::HasSubstr;

const std::vector<double> kDefaultSet = {520, 540, 560, 576, 600};

std::vector<double> same(double v, size_t n = 5) { return std::vector<double>(n, v); }

const spectral::ExtinctionTable& table() {
  static const spectral::ExtinctionTable t = spectral::ExtinctionTable::prahl();
  return t;
}

OximetryModel makeModel(Method method, double fwhm, const std::vector<double>& wl = kDefaultSet,
                        bool gls = false) {
  ModelOptions o;
  o.method = method;
  o.gls = gls;
  auto m = OximetryModel::create(wl, same(fwhm, wl.size()), table(), o);
  EXPECT_TRUE(m.ok()) << m.status();
  return std::move(m).value();
}

std::vector<double> absorbance(const std::vector<double>& R) {
  std::vector<double> A;
  for (double r : R) A.push_back(-std::log10(r));
  return A;
}

// Monte Carlo of the notes: StO2 0..100 % in 10 % steps, `draws` tissue samples each, noise R·(1 +
// N(0,1)/snr) (snr ≤ 0: noise free), averaged over `roi_pixels` independent noisy pixels. Returns RMSE in pp.
struct McResult {
  double rmse_pp = 0.0, bias_pp = 0.0;
  int invalid = 0, total = 0;
  double min_sto2 = 1.0, max_sto2 = 0.0;
};

McResult monteCarlo(const OximetryModel& model, double fwhm_data, double snr, int draws = 400,
                    int roi_pixels = 1, uint64_t seed = 42, const std::vector<double>& wl = kDefaultSet) {
  const ForwardModel fm(wl, same(fwhm_data, wl.size()), table());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  McResult out;
  double se = 0.0, sb = 0.0;
  for (int step = 0; step <= 10; ++step) {
    const double s_true = step / 10.0;
    for (int d = 0; d < draws; ++d) {
      const auto R0 = fm.reflectance(mvhsi::testing::drawSample(rng, s_true));
      std::vector<double> R(R0.size(), 0.0);
      for (int p = 0; p < roi_pixels; ++p) {
        for (size_t k = 0; k < R.size(); ++k) R[k] += R0[k] * (1.0 + (snr > 0.0 ? noise(rng) / snr : 0.0));
      }
      for (double& r : R) r /= roi_pixels;
      const auto fit = model.fitReflectance(R.data());
      ++out.total;
      if (!fit.valid) {
        ++out.invalid;
        continue;
      }
      out.min_sto2 = std::min(out.min_sto2, fit.sto2);
      out.max_sto2 = std::max(out.max_sto2, fit.sto2);
      se += std::pow(100.0 * (fit.sto2 - s_true), 2.0);
      sb += 100.0 * (fit.sto2 - s_true);
    }
  }
  const int n = out.total - out.invalid;
  out.rmse_pp = std::sqrt(se / n);
  out.bias_pp = sb / n;
  return out;
}

// Item 2: noise-free Beer–Lambert data with delta passbands are inverted exactly, for any baseline and cL.
TEST(Oximetry, DeltaPassbandsInvertExactly) {
  for (Method method : {Method::WideGap, Method::Unmix}) {
    const OximetryModel model = makeModel(method, 0.0);
    const ForwardModel fm(kDefaultSet, same(0.0), table());
    std::mt19937_64 rng(7);
    for (int step = 0; step <= 10; ++step) {
      for (int d = 0; d < 20; ++d) {
        TissueSample s = mvhsi::testing::drawSample(rng, step / 10.0);
        // 0.5e-6 … 3.75e-5 M·cm; more would push A past 4 OD, where R < 1e-4 is clipped by design.
        s.cl *= std::array<double, 3>{0.1, 1.0, 2.5}[static_cast<size_t>(d % 3)];
        const auto R = fm.reflectance(s);
        const auto fit = model.fitReflectance(R.data());
        ASSERT_TRUE(fit.valid);
        // 1e-6 pp: double rounding of −log10 R (~1e-16·A) through the solve, many orders below this.
        ASSERT_NEAR(100.0 * fit.sto2, 100.0 * s.sto2, 1e-6) << methodName(method) << " S=" << s.sto2;
        ASSERT_NEAR(fit.thb / s.cl, 1.0, 1e-9);
        ASSERT_LT(fit.residual, 1e-9);
      }
    }
  }
}

// Item 3: the operator cancels a + bλ; the result does not depend on the log base or on cL.
TEST(Oximetry, BaselineLogBaseAndPathLengthInvariance) {
  for (Method method : {Method::WideGap, Method::Unmix}) {
    const OximetryModel model = makeModel(method, 7.0);
    const auto& T = model.transform();
    Eigen::VectorXd baseline(5);
    for (int k = 0; k < 5; ++k)
      baseline(k) = 0.37 + 3.1e-3 * (kDefaultSet[k] - 560.0) + 2e-3 * kDefaultSet[k];
    // < 1e-12 relative to what the rows would give without cancellation (‖T‖·‖baseline‖).
    EXPECT_LT((T * baseline).norm(), 1e-12 * T.norm() * baseline.norm()) << methodName(method);

    const ForwardModel fm(kDefaultSet, same(7.0), table());
    TissueSample s{0.63, 1e-5, 0.2, 1e-3, 0.0};
    const auto A10 = absorbance(fm.reflectance(s));
    std::vector<double> Ae;
    for (double a : A10) Ae.push_back(a * std::log(10.0));
    const auto f10 = model.fitAbsorbance(A10.data());
    const auto fe = model.fitAbsorbance(Ae.data());
    EXPECT_NEAR(fe.sto2, f10.sto2, 1e-12);
    EXPECT_NEAR(fe.thb / f10.thb, std::log(10.0), 1e-12);
    // Delta passbands: StO2 independent of cL over 1.5 decades, up to A ≈ 3 OD (R ≥ 1e-4 is not clipped);
    // band averaging would add a small cL-dependent nonlinearity, which item 4 bounds.
    const OximetryModel delta = makeModel(method, 0.0);
    const ForwardModel fd(kDefaultSet, same(0.0), table());
    for (double cl : {1e-6, 1e-5, 4e-5}) {
      s.cl = cl;
      EXPECT_NEAR(delta.fitReflectance(fd.reflectance(s).data()).sto2, 0.63, 1e-10) << cl;
    }
  }
}

// Item 4: 7 nm passbands, noise free: band-averaged ε keeps RMSE < 0.5 pp (the rest is the nonlinearity of
// averaging R = 10^−A over the band); centre-wavelength ε biases StO2 by about −4 pp (notes: −4.0).
TEST(Oximetry, BandAveragedExtinctionRemovesPassbandBias) {
  const OximetryModel averaged = makeModel(Method::WideGap, 7.0);
  const auto avg = monteCarlo(averaged, 7.0, 0.0, 40);
  EXPECT_LT(avg.rmse_pp, 0.5);
  ModelOptions centre;
  centre.band_average = false;
  const auto centre_model = OximetryModel::create(kDefaultSet, same(7.0), table(), centre).value();
  const auto c = monteCarlo(centre_model, 7.0, 0.0, 40);
  EXPECT_LT(c.bias_pp, -2.0) << "centre-wavelength ε should bias low by ~4 pp; got " << c.bias_pp;
  EXPECT_GT(c.bias_pp, -6.0);
  // 2 nm (OL490): the bias shrinks (notes: −0.5 pp), so the band averaging matters mostly for the LCTF.
  const auto centre2 = OximetryModel::create(kDefaultSet, same(2.0), table(), centre).value();
  EXPECT_GT(monteCarlo(centre2, 2.0, 0.0, 40).bias_pp, -1.5);
}

// Item 5: Monte Carlo RMSE of the default set at 7 nm, both methods: SNR 100 → 2.2 ± 0.4 pp, SNR 30 → 7.2
// ± 1.0. The ± are the notes' tolerances; they cover the sampling error of 4400 draws (~1.1 % of the RMSE)
// and grid/interpolation differences between this implementation and the notes' numpy one.
TEST(Oximetry, MonteCarloMatchesTheNotes) {
  for (Method method : {Method::WideGap, Method::Unmix}) {
    const OximetryModel model = makeModel(method, 7.0);
    const auto hi = monteCarlo(model, 7.0, 100.0);
    const auto lo = monteCarlo(model, 7.0, 30.0);
    RecordProperty(std::string(methodName(method)) + "_snr100_rmse_pp", std::to_string(hi.rmse_pp));
    RecordProperty(std::string(methodName(method)) + "_snr30_rmse_pp", std::to_string(lo.rmse_pp));
    EXPECT_NEAR(hi.rmse_pp, 2.2, 0.4) << methodName(method);
    EXPECT_NEAR(lo.rmse_pp, 7.2, 1.0) << methodName(method);
    // NNLS keeps every estimate a saturation.
    EXPECT_GE(lo.min_sto2, 0.0);
    EXPECT_LE(lo.max_sto2, 1.0);
    // A pixel only loses its value when the noise swamps all haemoglobin signal: rare at SNR 30.
    EXPECT_LT(lo.invalid, lo.total / 100);
  }
}

// Error propagation agrees with the Monte Carlo where NNLS clipping is inactive (StO2 50 %): the analytic SD
// from OximetryModel::predictedSto2Sd, averaged over the cL distribution, is the RMSE the MC should see.
TEST(Oximetry, PredictedNoiseMatchesMonteCarloAtMidSaturation) {
  const OximetryModel model = makeModel(Method::WideGap, 7.0);
  const ForwardModel fm(kDefaultSet, same(7.0), table());
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  double se = 0.0, pred = 0.0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const auto s = mvhsi::testing::drawSample(rng, 0.5);
    auto R = fm.reflectance(s);
    for (double& r : R) r *= 1.0 + noise(rng) / 100.0;
    se += std::pow(model.fitReflectance(R.data()).sto2 - 0.5, 2.0);
    pred += std::pow(model.predictedSto2Sd(0.5, s.cl, 100.0), 2.0);
  }
  // Sampling error of an RMSE from 4000 draws ≈ 1/√(2·4000) ≈ 1.1 %; 5 % allows for the first-order
  // expansion.
  EXPECT_NEAR(std::sqrt(se / n) / std::sqrt(pred / n), 1.0, 0.05);
}

// The goal: ≤ 3 pp RMSE over the 0–100 % sweep at realistic SNR with the LCTF passband.
// Realistic: the C4742 CCD (~18 ke⁻ full well) near half well gives shot-noise SNR ≈ √9000 ≈ 95 per pixel
// (→ "SNR 100, one pixel"); a dim band (SNR 30 per pixel) reaches it over a 3×3 ROI (noise / √9 → SNR 90).
TEST(Oximetry, AccuracyGoalAtRealisticSnr) {
  for (Method method : {Method::WideGap, Method::Unmix}) {
    for (double fwhm : {7.0, 2.0}) {
      const OximetryModel model = makeModel(method, fwhm);
      const auto pixel = monteCarlo(model, fwhm, 100.0, 200, 1, 11);
      const auto roi = monteCarlo(model, fwhm, 30.0, 200, 9, 12);
      EXPECT_LE(pixel.rmse_pp, 3.0) << methodName(method) << " FWHM " << fwhm << " SNR 100 per pixel";
      EXPECT_LE(roi.rmse_pp, 3.0) << methodName(method) << " FWHM " << fwhm << " SNR 30, 3x3 ROI";
    }
  }
}

// Item 6: NNLS edges. Estimates stay in [0, 1]; negative haemoglobin is "invalid", never a NaN-valued
// success.
TEST(Oximetry, NonNegativeEdges) {
  const OximetryModel model = makeModel(Method::WideGap, 7.0);
  const auto& E = model.extinction();
  // Pure HbO2 and pure Hb with noise land on the edges, not beyond.
  const auto edges = monteCarlo(model, 7.0, 30.0, 100);
  EXPECT_GE(edges.min_sto2, 0.0);
  EXPECT_LE(edges.max_sto2, 1.0);
  // All-negative y: absorbance = −(E·c) + baseline, i.e. "negative blood".
  std::vector<double> A(5);
  for (int k = 0; k < 5; ++k) A[k] = 0.3 - 1e-5 * (E(k, 0) + E(k, 1));
  const auto f = model.fitAbsorbance(A.data());
  EXPECT_FALSE(f.valid);
  EXPECT_EQ(f.hbo2, 0.0);
  EXPECT_EQ(f.hb, 0.0);
  // A flat spectrum (white paper) has no haemoglobin either.
  const std::vector<double> flat = same(0.8);
  EXPECT_FALSE(model.fitReflectance(flat.data()).valid);
  // Garbage reflectances never give a StO2 outside [0, 1].
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(1e-3, 1.5);
  for (int i = 0; i < 2000; ++i) {
    std::vector<double> R(5);
    for (double& r : R) r = u(rng);
    const auto g = model.fitReflectance(R.data());
    if (g.valid) {
      ASSERT_GE(g.sto2, 0.0);
      ASSERT_LE(g.sto2, 1.0);
    }
  }
}

// Item 7: wide-gap with GLS weighting (D·Dᵀ)⁻¹ is direct unmixing: same row space, whitened.
TEST(Oximetry, GlsSecondDerivativeEqualsUnmixing) {
  for (const auto& wl : {kDefaultSet, std::vector<double>{510, 528, 544, 560, 576, 592, 610}}) {
    const OximetryModel gls = makeModel(Method::WideGap, 7.0, wl, true);
    const OximetryModel unmix = makeModel(Method::Unmix, 7.0, wl);
    std::mt19937_64 rng(9);
    std::normal_distribution<double> noise(0.0, 0.02);
    const ForwardModel fm(wl, same(7.0, wl.size()), table());
    for (int i = 0; i < 200; ++i) {
      auto A = absorbance(fm.reflectance(mvhsi::testing::drawSample(rng, (i % 11) / 10.0)));
      for (double& a : A) a += noise(rng);
      const auto fg = gls.fitUnconstrained(A.data());
      const auto fu = unmix.fitUnconstrained(A.data());
      ASSERT_NEAR(fg.hbo2, fu.hbo2, 1e-9 * std::abs(fu.thb));
      ASSERT_NEAR(fg.hb, fu.hb, 1e-9 * std::abs(fu.thb));
      if (std::abs(fu.thb) > 1e-7) {
        ASSERT_NEAR(fg.sto2, fu.sto2, 1e-9);
      }
    }
  }
}

// With 7 bands the second differences are plain (not GLS) by default and still beat the goal; a densely
// sampled cube (every 4 nm) uses the 20 nm gap stencil.
TEST(Oximetry, AnyBandSetOfFiveOrMore) {
  std::vector<double> dense;
  for (double w = 500; w <= 620; w += 4) dense.push_back(w);
  for (const auto& wl : {std::vector<double>{510, 528, 544, 560, 576, 592, 610}, dense}) {
    for (Method method : {Method::WideGap, Method::Unmix}) {
      const OximetryModel model = makeModel(method, 7.0, wl);
      // Error propagation: more bands → more averaging; the 5-band bound (3 pp at SNR 100) must still hold.
      const auto r = monteCarlo(model, 7.0, 100.0, 60, 1, 21, wl);
      EXPECT_LE(r.rmse_pp, 3.0) << methodName(method) << " " << wl.size() << " bands: " << model.describe();
    }
  }
}

TEST(Oximetry, ModelErrorsAreClear) {
  auto four = OximetryModel::create({520, 540, 560, 576}, same(7.0, 4), table());
  ASSERT_FALSE(four.ok());
  EXPECT_EQ(four.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(four.status()), HasSubstr("4 bands given"));
  auto dup = OximetryModel::create({520, 540, 540, 576, 600}, same(7.0), table());
  EXPECT_THAT(messageOf(dup.status()), HasSubstr("duplicates"));
  auto outside = OximetryModel::create({520, 540, 560, 576, 999}, same(7.0), table());
  EXPECT_EQ(outside.status().code(), absl::StatusCode::kOutOfRange);
  ModelOptions mel;
  mel.method = Method::Unmix;
  mel.melanin = true;
  EXPECT_FALSE(OximetryModel::create(kDefaultSet, same(7.0), table(), mel).ok());
  EXPECT_FALSE(parseMethod("sdr").ok());
  EXPECT_EQ(parseMethod("unmix").value(), Method::Unmix);
}

}  // namespace
}  // namespace mvhsi::oximetry
