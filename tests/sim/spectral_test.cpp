// SPDX-License-Identifier: Apache-2.0
// The spectral module against closed forms: diffusion reflectance approximations, passband integrals,
// Beer–Lambert patches through the whole frame/white/dark chain, sensor offsets, binning and ROI.
#include <gtest/gtest.h>

#include <cmath>

#include "core/spectral/extinction.h"
#include "sim/spectral_model.h"
#include "sim/spectral_renderer.h"
#include "test_util.h"

namespace mvhsi::sim {
namespace {

const spectral::ExtinctionTable& prahl() {
  static const spectral::ExtinctionTable t = spectral::ExtinctionTable::prahl();
  return t;
}

TEST(Farrell, ClosedFormLimitsAndChebyshevAccuracy) {
  const double a = mismatchA(1.4);
  EXPECT_NEAR(farrellReflectance(0.0, 10.0, a), 1.0, 1e-15);  // no absorption: all light returns
  EXPECT_LT(farrellReflectance(5.0, 10.0, a), farrellReflectance(1.0, 10.0, a));
  const FarrellChebyshev cheb(a);
  double worst = 0;
  for (int i = 0; i <= 10000; ++i) {
    const double q = i / 10000.0;
    worst = std::max(worst, std::abs(cheb(q) - farrellReflectance(q * q, 1.0 - q * q, a)));
  }
  EXPECT_LT(worst, 1e-9);  // documented: far below any photon noise (≥ 1e-3)
}

SpectralGrid lctfGrid(double centre, double fwhm, double peak, double step) {
  SpectralFrameRequest r;
  r.illumination.start_nm = 380;
  r.illumination.step_nm = 1;
  r.illumination.values.assign(401, 1.0);  // flat source
  r.filter = FilterBand{centre, fwhm, peak};
  r.step_nm = step;
  return SpectralRenderer::integrationGrid(r, testing::rigConfig().ccd);
}

TEST(Passband, LctfIntegralMatchesTheAnalyticGaussian) {
  // Flat source; QE is linear on 550–600 nm, so the Gaussian-weighted integral of QE is QE(centre) exactly:
  // Σ w = Φ·QE(575)·T·FWHM·√(π/(4 ln 2)). The trapezoid rule on a Gaussian with h ≤ FWHM/4 is exact to
  // ~e^{−2π²σ²/h²} < 1e-10 and the ±3 FWHM truncation leaves 1e-11.
  const auto ccd = testing::rigConfig().ccd;
  for (double step : {1.0, 0.5, 0.25}) {
    const SpectralGrid g = lctfGrid(575.0, 7.0, 0.3, step);
    const double expect = ccd.electrons_per_s_per_nm * ccdQuantumEfficiency(575.0) * 0.3 * 7.0 *
                          std::sqrt(M_PI / (4 * std::log(2.0)));
    EXPECT_NEAR(g.sum() / expect, 1.0, 1e-6) << "step " << step;
    for (size_t k = 1; k < g.nm.size(); ++k) EXPECT_LE(g.nm[k] - g.nm[k - 1], 1.0 + 1e-12);  // ≤ 1 nm steps
  }
  // An OL490 band (no filter): the source itself is the 2 nm Gaussian.
  SpectralFrameRequest r;
  r.illumination = SampledSpectrum::band(575.0, 2.0);
  const SpectralGrid g = SpectralRenderer::integrationGrid(r, ccd);
  EXPECT_NEAR(g.sum() / (ccd.electrons_per_s_per_nm * ccdQuantumEfficiency(575.0) * 2.0 *
                         std::sqrt(M_PI / (4 * std::log(2.0)))),
              1.0, 1e-4);  // the band is tabulated at 0.25 nm and linearly interpolated: ~1e-5
}

TEST(TissueBand, BatchedFloatPathMatchesTheExactModel) {
  TissueOptics o;
  o.melanin_fraction = 0.03;
  const TissueModel model(prahl(), o);
  const SpectralGrid g = lctfGrid(560.0, 7.0, 0.3, 0.5);
  const TissueBand band(model, g);
  std::vector<float> s2, th, sc, out(64);
  for (int i = 0; i < 64; ++i) {
    s2.push_back(float(i / 63.0));
    th.push_back(float(10 + 3 * i));
    sc.push_back(float(0.5 + i / 40.0));
  }
  band.integrate(s2.data(), th.data(), sc.data(), 64, out.data());
  for (int i = 0; i < 64; ++i) {
    const TissueState st{s2[size_t(i)], th[size_t(i)], sc[size_t(i)]};
    double exact = 0;
    for (size_t k = 0; k < g.nm.size(); ++k) exact += g.weight[k] * model.reflectance(g.nm[k], st);
    EXPECT_NEAR(band.integrate(st) / exact, 1.0, 1e-9);
    // Single precision: ~50 float operations per wavelength, accumulated over ~40 wavelengths.
    EXPECT_NEAR(out[size_t(i)] / exact, 1.0, 2e-5);
  }
}

// A scene of two haemoglobin films (pure HbO2 and pure Hb, Beer–Lambert on a white diffuser) and a grey
// card, all in the target plane where the white reference tile sits.
std::shared_ptr<Scene> patchScene(double z, double cl) {
  auto s = std::make_shared<Scene>();
  for (double sto2 : {1.0, 0.0}) {
    Material m;
    m.kind = SpectralKind::HbFilm;
    m.albedo = 0.9;
    m.film_cl_mol_cm = cl;
    m.nominal.sto2 = sto2;
    const int mi = s->addMaterial(m);
    const double x0 = sto2 > 0.5 ? -20.0 : 0.0;
    s->addObject(sto2 > 0.5 ? "hbo2" : "hb",
                 std::make_unique<RectShape>(Mat3::Identity(), Vec3(x0, -10, z), 0, 20, 0, 20), mi);
  }
  Material grey;
  grey.albedo = 0.5;
  s->addObject("grey", std::make_unique<RectShape>(Mat3::Identity(), Vec3(-20, 10, z), 0, 40, 0, 15),
               s->addMaterial(grey));
  Material cloth;
  cloth.albedo = 0.03;
  s->addObject("cloth",
               std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, z + 40), -500, 500, -500, 500),
               s->addMaterial(cloth), false);
  return s;
}

struct RoiStats {
  double mean = 0, var = 0;
  int n = 0;
};
RoiStats roi(const cv::Mat& m, const cv::Rect& r) {
  RoiStats s;
  double a = 0, b = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) {
      const double v = m.at<uint16_t>(y, x);
      a += v;
      b += v * v;
      ++s.n;
    }
  s.mean = a / s.n;
  s.var = b / s.n - s.mean * s.mean;
  return s;
}

// The CCD pixel rectangle around where a target-plane point appears.
cv::Rect ccdRoi(const Rig& rig, const Vec3& p, int half) {
  const CcdConfig& c = rig.config().ccd;
  Vec2 px;
  c.camera.project(c.rotation * (p - c.centre_mm), &px);
  return cv::Rect(int(px.x()) - half, int(px.y()) - half, 2 * half, 2 * half);
}

TEST(SpectralRender, PureHbO2AndHbPatchesReproduceTheExtinctionSpectra) {
  const auto cfg = testing::rigConfig();
  auto rig = std::make_shared<Rig>(cfg);
  const double cl = 1.5e-5;  // M·cm: absorbance 0.05–0.8 over the band set
  auto scene = patchScene(cfg.target_distance_mm, cl);
  SpectralRenderer sr(rig, scene);
  const cv::Rect r_oxy = ccdRoi(*rig, Vec3(-10, 0, cfg.target_distance_mm), 25);
  const cv::Rect r_deoxy = ccdRoi(*rig, Vec3(10, 0, cfg.target_distance_mm), 25);
  const CcdConfig& cc = cfg.ccd;
  const double e_per_dn = cc.full_well_e / 4095.0;
  for (double nm : {520.0, 540.0, 560.0, 576.0, 600.0}) {
    SpectralFrameRequest req;
    req.illumination = SampledSpectrum::band(nm, 2.0);  // OL490, no filter
    req.exposure_s = sr.autoExposure(req);
    req.seed = uint64_t(nm);
    auto frame = sr.render(req);
    req.white_reference = true;
    req.seed += 1000;
    auto white = sr.render(req);
    req.white_reference = false;
    req.illumination = SampledSpectrum{};
    req.seed += 1000;
    auto dark = sr.render(req);
    ASSERT_TRUE(frame.ok() && white.ok() && dark.ok());
    // The band's weights, independently: source band × QE (the white tile's reflectance is the same curve
    // the renderer uses, so R = r_W·(I − D)/(W − D) is the calibrated reflectance).
    double wsum = 0, wr[2] = {0, 0}, weps[2] = {0, 0}, wrw = 0;
    for (double l = nm - 6; l <= nm + 6; l += 0.05) {
      const double w = gaussianPassband(l, nm, 2.0, 1.0) * ccdQuantumEfficiency(l);
      wsum += w;
      wrw += w * spectralonReflectance(l);
      for (int k = 0; k < 2; ++k) {
        const double eps = k == 0 ? prahl().hbo2(l) : prahl().hb(l);
        wr[k] += w * 0.9 * std::pow(10.0, -cl * eps);
        weps[k] += w * eps;
      }
    }
    const double rw = wrw / wsum;
    for (int k = 0; k < 2; ++k) {
      const cv::Rect& box = k == 0 ? r_oxy : r_deoxy;
      const RoiStats i = roi(*frame, box), wt = roi(*white, box), d = roi(*dark, box);
      const double refl = rw * (i.mean - d.mean) / (wt.mean - d.mean);
      const double expect = wr[k] / wsum;
      // Noise of the ROI means: per-pixel variances measured in the frames, / n; propagated to R.
      const double si = std::sqrt(i.var / i.n), sw = std::sqrt(wt.var / wt.n);
      const double sigma_r = refl * std::hypot(si / (i.mean - d.mean), sw / (wt.mean - d.mean));
      EXPECT_NEAR(refl, expect, 4 * sigma_r + 2e-4) << nm << " nm, " << (k == 0 ? "HbO2" : "Hb");
      // Extinction-shaped: −log10(R/0.9)/cL is the band-averaged ε (2 nm band: the average of 10^(−cLε)
      // and 10^(−cL·avg ε) differ by < 0.1 %).
      const double eps_measured = -std::log10(refl / 0.9) / cl;
      const double eps_band = weps[k] / wsum;
      EXPECT_NEAR(eps_measured / eps_band, 1.0, 0.01 + 4 * sigma_r / refl / (std::log(10.0) * cl * eps_band))
          << nm << " nm";
    }
    (void)e_per_dn;
  }
}

TEST(SpectralRender, DarkAndWhiteFramesBehaveLikeTheSensor) {
  const auto cfg = testing::rigConfig();
  auto rig = std::make_shared<Rig>(cfg);
  auto scene = patchScene(cfg.target_distance_mm, 1.5e-5);
  SpectralRenderer sr(rig, scene);
  const CcdConfig& cc = cfg.ccd;
  SpectralFrameRequest req;
  req.illumination = SampledSpectrum::halogen(3100);
  req.filter = FilterBand{560.0, 7.0, lctfPeakTransmission(560.0)};
  req.exposure_s = sr.autoExposure(req);
  const double e_per_dn = cc.full_well_e / 4095.0;
  // Dark: bias + dark current, noise = read noise (dark shot noise is < 0.1 e⁻ here).
  SpectralFrameRequest dreq = req;
  dreq.illumination = SampledSpectrum{};
  auto dark = sr.render(dreq);
  ASSERT_TRUE(dark.ok());
  const RoiStats d = roi(*dark, cv::Rect(0, 0, dark->cols, dark->rows));
  const double dark_e = cc.dark_e_per_s * req.exposure_s;
  EXPECT_NEAR(d.mean, cc.bias_dn_12bit + dark_e / e_per_dn, 0.02);  // 1.4M pixels: σ_mean ≈ 0.002 DN
  // Read noise in DN plus the quantisation variance 1/12 DN².
  EXPECT_NEAR(std::sqrt(d.var), std::sqrt(std::pow(cc.read_noise_e / e_per_dn, 2) + 1.0 / 12), 0.02);
  // White: auto exposure puts the Spectralon at 70 % of full well at the reference point (image centre).
  SpectralFrameRequest wreq = req;
  wreq.white_reference = true;
  auto white = sr.render(wreq);
  ASSERT_TRUE(white.ok());
  const cv::Rect centre = ccdRoi(*rig, Vec3(0, 0, cfg.target_distance_mm), 10);
  const RoiStats w = roi(*white, centre);
  // The CCD's centre is 0.35 mm off the axis and 1.2 mm forward: irradiance and vignetting at the ROI
  // differ from the reference point by < 1 %.
  EXPECT_NEAR((w.mean - d.mean) * e_per_dn / (0.7 * cc.full_well_e), 1.0, 0.015);
  double maxv;
  cv::minMaxLoc(*white, nullptr, &maxv);
  EXPECT_LT(maxv, 4095);  // not saturated anywhere
  // A grey card at the same place as the white tile: (I − D)/(W − D) = albedo / r_W.
  auto frame = sr.render(req);
  ASSERT_TRUE(frame.ok());
  const cv::Rect grey = ccdRoi(*rig, Vec3(0, 17, cfg.target_distance_mm), 20);
  const RoiStats i = roi(*frame, grey), wg = roi(*white, grey), dg = roi(*dark, grey);
  const double ratio = (i.mean - dg.mean) / (wg.mean - dg.mean);
  EXPECT_NEAR(ratio * spectralonReflectance(560.0), 0.5, 0.004);  // 1600 px: noise ~5e-4; r_W varies 0.1 %
}

TEST(SpectralRender, BinningRoiAndBitDepthFollowTheSensor) {
  auto rig = std::make_shared<Rig>(testing::rigConfig({{"ccd.noise", "false"}}));
  auto scene = patchScene(rig->config().target_distance_mm, 1.5e-5);
  SpectralRenderer sr(rig, scene);
  SpectralFrameRequest req;
  req.illumination = SampledSpectrum::halogen(3100);
  req.filter = FilterBand{576.0, 7.0, 0.33};
  req.exposure_s = 0.05;
  auto full = sr.render(req);
  ASSERT_TRUE(full.ok());
  // ROI: exactly the crop of the full frame (noise off).
  SpectralFrameRequest rr = req;
  rr.roi = cv::Rect(300, 200, 400, 320);
  auto crop = sr.render(rr);
  ASSERT_TRUE(crop.ok());
  EXPECT_EQ(crop->size(), cv::Size(400, 320));
  EXPECT_EQ(cv::norm((*full)(rr.roi), *crop, cv::NORM_INF), 0.0);
  // Binning 2: the charge of 4 pixels with one bias and one read-out; compare in electrons (±1 DN rounding).
  const CcdConfig& cc = rig->config().ccd;
  const double e_per_dn = cc.full_well_e / 4095.0, bias = cc.bias_dn_12bit;
  SpectralFrameRequest br = req;
  br.binning = 2;
  auto binned = sr.render(br);
  ASSERT_TRUE(binned.ok());
  EXPECT_EQ(binned->size(), cv::Size(672, 512));
  int checked = 0;
  for (int y = 100; y < 400; y += 37)
    for (int x = 100; x < 600; x += 41) {
      double e4 = 0;
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) e4 += (full->at<uint16_t>(2 * y + j, 2 * x + i) - bias) * e_per_dn;
      const double eb = (binned->at<uint16_t>(y, x) - bias) * e_per_dn;
      EXPECT_NEAR(eb, e4, 3 * e_per_dn);  // four roundings of ±½ DN plus one: < 3 DN
      ++checked;
    }
  EXPECT_GT(checked, 50);
  // 16 bits: the same electrons, 16× finer digital numbers.
  SpectralFrameRequest r16 = req;
  r16.bit_depth = 16;
  auto f16 = sr.render(r16);
  ASSERT_TRUE(f16.ok());
  for (int y = 100; y < 900; y += 97)
    for (int x = 100; x < 1200; x += 89)
      EXPECT_NEAR((f16->at<uint16_t>(y, x) - 16 * bias) / 16.0, full->at<uint16_t>(y, x) - bias, 0.6);
  // Bad settings are refused with the device name in the message.
  SpectralFrameRequest bad = req;
  bad.binning = 3;
  EXPECT_EQ(sr.render(bad).status().code(), absl::StatusCode::kInvalidArgument);
  bad = req;
  bad.roi = cv::Rect(1300, 0, 100, 100);
  EXPECT_EQ(sr.render(bad).status().code(), absl::StatusCode::kOutOfRange);
}

TEST(SpectralRender, TissuePatchMatchesTheExactDiffusionModel) {
  const auto cfg = testing::rigConfig({{"realism.specular", "false"}, {"realism.skin_texture", "false"}});
  auto rig = std::make_shared<Rig>(cfg);
  auto scene = std::make_shared<Scene>();
  TissueOptics o;
  o.melanin_fraction = 0.02;
  Material m;
  m.kind = SpectralKind::Tissue;
  m.optics = o;
  m.nominal = TissueState{0.8, 50.0, 1.0};
  const double z = cfg.target_distance_mm;
  scene->addObject("tissue", std::make_unique<RectShape>(Mat3::Identity(), Vec3(0, 0, z), -30, 30, -30, 30),
                   scene->addMaterial(m));
  SpectralRenderer sr(rig, scene);
  const TissueModel model(prahl(), o);
  const cv::Rect box = ccdRoi(*rig, Vec3(0, 0, z), 25);
  for (double nm : {540.0, 560.0, 576.0}) {
    SpectralFrameRequest req;
    req.illumination = SampledSpectrum::halogen(3100);
    req.filter = FilterBand{nm, 7.0, lctfPeakTransmission(nm)};
    req.exposure_s = sr.autoExposure(req);
    auto f = sr.render(req);
    req.white_reference = true;
    auto w = sr.render(req);
    req.white_reference = false;
    req.illumination = {};
    auto d = sr.render(req);
    ASSERT_TRUE(f.ok() && w.ok() && d.ok());
    double wsum = 0, wr = 0, wrw = 0;
    for (double l = nm - 21; l <= nm + 21; l += 0.1) {
      const double wt = halogenRelative(l) * gaussianPassband(l, nm, 7.0, 1.0) * ccdQuantumEfficiency(l);
      wsum += wt;
      wr += wt * model.reflectance(l, m.nominal);
      wrw += wt * spectralonReflectance(l);
    }
    const RoiStats i = roi(*f, box), ws = roi(*w, box), ds = roi(*d, box);
    const double refl = (wrw / wsum) * (i.mean - ds.mean) / (ws.mean - ds.mean);
    const double sigma = refl * std::hypot(std::sqrt(i.var / i.n) / (i.mean - ds.mean),
                                           std::sqrt(ws.var / ws.n) / (ws.mean - ds.mean));
    EXPECT_NEAR(refl, wr / wsum, 4 * sigma + 2e-4) << nm;
  }
}

}  // namespace
}  // namespace mvhsi::sim
