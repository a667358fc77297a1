// SPDX-License-Identifier: Apache-2.0
#include "sim/spectral_model.h"

#include <algorithm>
#include <cmath>

namespace mvhsi::sim {

namespace {

constexpr double kLn10 = 2.302585092994046;

// Piecewise-linear table lookup (clamped at the ends).
double table(const std::vector<std::pair<double, double>>& t, double x) {
  if (x <= t.front().first) return t.front().second;
  if (x >= t.back().first) return t.back().second;
  for (size_t i = 1; i < t.size(); ++i) {
    if (x <= t[i].first) {
      const double a = (x - t[i - 1].first) / (t[i].first - t[i - 1].first);
      return t[i - 1].second + a * (t[i].second - t[i - 1].second);
    }
  }
  return t.back().second;
}

// Jacques' bloodless dermis / skin baseline absorption, cm⁻¹ (Jacques 1998, omlc.org/news/jan98).
double bloodlessMua(double nm) { return 0.244 + 85.3 * std::exp(-(nm - 154.0) / 66.2); }
// Melanosome interior absorption, cm⁻¹ (Jacques 1996).
double melanosomeMua(double nm) { return 6.6e11 * std::pow(nm, -3.33); }

double farrellOfQ(double q, double a) {
  const double s3 = std::sqrt(3.0) * q;
  return 0.5 * (1.0 - q * q) * (1.0 + std::exp(-(4.0 / 3.0) * a * s3)) * std::exp(-s3);
}

}  // namespace

double farrellReflectance(double mua, double musp, double a_mismatch) {
  const double t = mua / (mua + musp);
  return farrellOfQ(std::sqrt(std::max(0.0, t)), a_mismatch);
}

double mismatchA(double n) {
  const double rid = -1.440 / (n * n) + 0.710 / n + 0.668 + 0.0636 * n;
  return (1.0 + rid) / (1.0 - rid);
}

FarrellChebyshev::FarrellChebyshev(double a) {
  constexpr int kNodes = 64;
  for (int k = 0; k <= kDegree; ++k) {
    double s = 0.0;
    for (int j = 0; j < kNodes; ++j) {
      const double th = M_PI * (j + 0.5) / kNodes;
      s += farrellOfQ(0.5 * (std::cos(th) + 1.0), a) * std::cos(k * th);
    }
    c_[size_t(k)] = 2.0 * s / kNodes;
  }
  c_[0] *= 0.5;
}

ReflectanceCurve ReflectanceCurve::of(const TissueOptics& optics) {
  ReflectanceCurve r;
  if (optics.reflectance == ReflectanceModel::MonteCarlo) {
    const McReflectance mc(optics.refractive_index);
    // Scene builders check the index (a stored table within 0.01); a missing table leaves R = 0.
    if (mc.ok()) r.c = mc.coefficients();
    r.q_min = kMcQMin;
    r.alpha = 2.0 / (1.0 - kMcQMin);
    r.beta = -(1.0 + kMcQMin) / (1.0 - kMcQMin);
    return r;
  }
  r.c = FarrellChebyshev(mismatchA(optics.refractive_index)).coefficients();
  return r;
}

double ReflectanceCurve::operator()(double q) const {
  const double x = alpha * std::max(q, q_min) + beta, x2 = 2.0 * x;
  double b1 = 0, b2 = 0;
  for (int k = kDegree; k >= 1; --k) {
    const double b0 = x2 * b1 - b2 + c[size_t(k)];
    b2 = b1;
    b1 = b0;
  }
  return x * b1 - b2 + c[0];
}

// --- TissueModel ---------------------------------------------------------------------------------------

TissueModel::TissueModel(const spectral::ExtinctionTable& table, const TissueOptics& optics)
    : table_(table),
      optics_(optics),
      a_(mismatchA(optics.refractive_index)),
      curve_(ReflectanceCurve::of(optics)) {}

double TissueModel::mua(double nm, const TissueState& s) const {
  const double blood = kLn10 * s.thb_uM * 1e-6 * (s.sto2 * table_.hbo2(nm) + (1.0 - s.sto2) * table_.hb(nm));
  return blood + (optics_.bloodless_baseline ? bloodlessMua(nm) : 0.0);
}

double TissueModel::musp(double nm, const TissueState& s) const {
  return s.scatter * optics_.mus_prime_500_per_cm * std::pow(nm / 500.0, -optics_.mus_power);
}

double TissueModel::epidermisTransmission(double nm) const {
  if (optics_.melanin_fraction <= 0.0) return 1.0;
  const double f = optics_.melanin_fraction;
  const double mua_epi = f * melanosomeMua(nm) + (1.0 - f) * bloodlessMua(nm);
  return std::exp(-2.0 * mua_epi * optics_.epidermis_mm * 0.1);
}

double TissueModel::reflectance(double nm, const TissueState& s) const {
  const double ma = mua(nm, s), ms = musp(nm, s);
  if (optics_.reflectance == ReflectanceModel::MonteCarlo) {
    return epidermisTransmission(nm) * curve_(std::sqrt(ma / (ma + ms)));
  }
  return epidermisTransmission(nm) * farrellReflectance(ma, ms, a_);
}

double SpectralGrid::sum() const {
  double s = 0;
  for (double w : weight) s += w;
  return s;
}

TissueBand::TissueBand(const TissueModel& model, const SpectralGrid& grid)
    : r_(ReflectanceCurve::of(model.optics())) {
  const TissueState unit{1.0, 0.0, 1.0};
  for (size_t k = 0; k < grid.nm.size(); ++k) {
    const double nm = grid.nm[k];
    if (grid.weight[k] == 0.0) continue;
    eo_.push_back(kLn10 * 1e-6 * model.table().hbo2(nm));
    ed_.push_back(kLn10 * 1e-6 * model.table().hb(nm));
    base_.push_back(model.optics().bloodless_baseline ? bloodlessMua(nm) : 0.0);
    musp_.push_back(model.musp(nm, unit));
    w_.push_back(grid.weight[k] * model.epidermisTransmission(nm));
  }
}

double TissueBand::integrate(const TissueState& s) const {
  double acc = 0.0;
  for (size_t k = 0; k < w_.size(); ++k) {
    const double mua = s.thb_uM * (s.sto2 * eo_[k] + (1.0 - s.sto2) * ed_[k]) + base_[k];
    const double musp = s.scatter * musp_[k];
    acc += w_[k] * r_(std::sqrt(mua / (mua + musp)));
  }
  return acc;
}

// Compiled for AVX2 as well as the baseline and chosen at load time (ifunc): 8 pixels per instruction
// instead of 4. Only element-wise IEEE add/mul/div/sqrt/max (AVX2 without FMA, nothing reassociated), so
// both versions give bit-identical frames.
// No clones in sanitized builds: the ifunc resolver runs while the loader relocates, before the sanitizer's
// runtime is up, and crashes there.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(__SANITIZE_THREAD__)
#define MVHSI_SIM_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MVHSI_SIM_CLONES
#endif
MVHSI_SIM_CLONES void TissueBand::integrate(const float* __restrict sto2, const float* __restrict thb,
                                            const float* __restrict scatter, int n,
                                            float* __restrict out) const {
  float c[ReflectanceCurve::kDegree + 1];
  for (int k = 0; k <= ReflectanceCurve::kDegree; ++k) c[k] = float(r_.c[size_t(k)]);
  const float alpha = float(r_.alpha), beta = float(r_.beta), q_min = float(r_.q_min);
  for (int i = 0; i < n; ++i) out[i] = 0.0f;
  // Wavelength-outer loop: the pixel loop is branch-free straight-line float arithmetic and vectorises.
  for (size_t k = 0; k < w_.size(); ++k) {
    const float eo = float(eo_[k]), ed = float(ed_[k]), base = float(base_[k]), ms = float(musp_[k]);
    const float w = float(w_[k]);
    for (int i = 0; i < n; ++i) {
      const float s = sto2[i];
      const float mua = thb[i] * (s * eo + (1.0f - s) * ed) + base;
      const float musp = scatter[i] * ms;
      const float q = std::max(std::sqrt(mua / (mua + musp)), q_min);
      const float x = alpha * q + beta, x2 = 2.0f * x;
      float b1 = 0.0f, b2 = 0.0f;
#pragma GCC unroll 17
      for (int d = ReflectanceCurve::kDegree; d >= 1; --d) {
        const float b0 = x2 * b1 - b2 + c[d];
        b2 = b1;
        b1 = b0;
      }
      out[i] += w * (x * b1 - b2 + c[0]);
    }
  }
}

TissueRgbLut::TissueRgbLut(const TissueModel& model, double thb_max_uM) : thb_max_(thb_max_uM) {
  table_.resize(size_t(kN) * kN);
  // The illuminant × channel weights per wavelength and their sums, once (recomputed for each of the 33²
  // entries they would be most of a shot's set-up).
  std::vector<double> nms;
  std::vector<Vec3> weights;
  Vec3 den = Vec3::Zero();
  for (double nm = 400.0; nm <= 700.0; nm += 2.0) {
    const double e = halogenRelative(nm);
    nms.push_back(nm);
    weights.emplace_back(e * dslrChannelSensitivity(0, nm), e * dslrChannelSensitivity(1, nm),
                         e * dslrChannelSensitivity(2, nm));
    den += weights.back();
  }
  for (int j = 0; j < kN; ++j) {
    for (int i = 0; i < kN; ++i) {
      const TissueState s{double(i) / (kN - 1), thb_max_uM * j / (kN - 1), 1.0};
      Vec3 num = Vec3::Zero();
      for (size_t k = 0; k < nms.size(); ++k) num += weights[k] * model.reflectance(nms[k], s);
      table_[size_t(j) * kN + i] = num.cwiseQuotient(den);
    }
  }
}

Vec3 TissueRgbLut::operator()(double sto2, double thb) const {
  const double x = std::clamp(sto2, 0.0, 1.0) * (kN - 1);
  const double y = std::clamp(thb / thb_max_, 0.0, 1.0) * (kN - 1);
  const int i = std::min(int(x), kN - 2), j = std::min(int(y), kN - 2);
  const double a = x - i, b = y - j;
  const Vec3* r0 = &table_[size_t(j) * kN + i];
  const Vec3* r1 = r0 + kN;
  return (1 - b) * ((1 - a) * r0[0] + a * r0[1]) + b * ((1 - a) * r1[0] + a * r1[1]);
}

// --- Instrument spectra --------------------------------------------------------------------------------

double ccdQuantumEfficiency(double nm) {
  static const std::vector<std::pair<double, double>> t = {
      {350, 0.25}, {380, 0.38}, {400, 0.52}, {450, 0.60}, {500, 0.66}, {550, 0.70}, {600, 0.71},
      {650, 0.69}, {700, 0.63}, {750, 0.55}, {800, 0.45}, {850, 0.34}, {900, 0.22}, {1000, 0.05}};
  return table(t, nm);
}

double lctfPeakTransmission(double nm) {
  static const std::vector<std::pair<double, double>> t = {{400, 0.05}, {420, 0.09}, {450, 0.16},
                                                           {500, 0.24}, {550, 0.30}, {600, 0.36},
                                                           {650, 0.41}, {700, 0.45}, {720, 0.46}};
  if (nm < 400 || nm > 720) return 0.0;
  return table(t, nm);
}

double halogenRelative(double nm, double temperature_k) {
  constexpr double c2 = 1.4387769e7;  // nm·K
  auto planck = [&](double l) { return std::pow(l, -5.0) / (std::exp(c2 / (l * temperature_k)) - 1.0); };
  return planck(nm) / planck(560.0);
}

double spectralonReflectance(double nm) {
  static const std::vector<std::pair<double, double>> t = {{350, 0.96}, {380, 0.975}, {400, 0.985},
                                                           {450, 0.99}, {700, 0.99},  {800, 0.99}};
  return table(t, nm);
}

double dslrChannelSensitivity(int channel, double nm) {
  static const double centre[3] = {462.0, 535.0, 602.0}, sigma[3] = {24.0, 32.0, 28.0};
  const double z = (nm - centre[channel]) / sigma[channel];
  const double ir_cut = 1.0 / (1.0 + std::exp((nm - 680.0) / 8.0));
  return std::exp(-0.5 * z * z) * ir_cut;
}

double gaussianPassband(double nm, double centre_nm, double fwhm_nm, double peak) {
  const double sigma = fwhm_nm / (2.0 * std::sqrt(2.0 * std::log(2.0)));
  const double z = (nm - centre_nm) / sigma;
  return peak * std::exp(-0.5 * z * z);
}

// --- Oxygen --------------------------------------------------------------------------------------------

double severinghausSaturation(double p) {
  if (p <= 0) return 0.0;
  return 1.0 / (23400.0 / (p * p * p + 150.0 * p) + 1.0);
}

double severinghausPo2(double s) {
  if (s <= 0) return 0.0;
  double lo = 0.0, hi = 1e4;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (severinghausSaturation(mid) < s ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double po2To37C(double po2, double temp_c) {
  if (po2 <= 0) return 0.0;
  double lnp = std::log(po2);
  const int steps = 200;
  const double dt = (37.0 - temp_c) / steps;
  for (int i = 0; i < steps; ++i) {
    const double p = std::exp(lnp);
    lnp += dt * (0.058 / (std::pow(0.243 * p / 100.0, 3.88) + 1.0) + 0.013);
  }
  return std::exp(lnp);
}

std::vector<PhantomRecipe> phantomRecipes(const PhantomChemistry& c, const std::vector<double>& doses) {
  const double v_l = c.volume_ml * 1e-3;
  const double heme_uM = 4.0 * c.thb_uM;
  auto content_umol = [&](double p) {
    return (c.alpha_uM_per_mmHg * p + heme_uM * severinghausSaturation(po2To37C(p, c.temperature_c))) * v_l;
  };
  const double initial = content_umol(c.po2_initial_mmHg);
  std::vector<PhantomRecipe> out;
  for (size_t i = 0; i < doses.size(); ++i) {
    PhantomRecipe r;
    r.index = int(i) + 1;
    r.dithionite_ml = doses[i];
    const double removed = c.efficiency * doses[i] * c.dithionite_mg_per_ml / 174.1 * 1e3;  // µmol
    const double left = initial - removed;
    double p = 0.0;
    if (left > 0) {
      double lo = 0.0, hi = c.po2_initial_mmHg;
      for (int it = 0; it < 200; ++it) {
        const double mid = 0.5 * (lo + hi);
        (content_umol(mid) < left ? lo : hi) = mid;
      }
      p = 0.5 * (lo + hi);
    }
    r.po2_mmHg = p;
    r.po2_37c_mmHg = po2To37C(p, c.temperature_c);
    r.sto2 = severinghausSaturation(r.po2_37c_mmHg);
    out.push_back(r);
  }
  return out;
}

// --- Occlusion -----------------------------------------------------------------------------------------

OcclusionCourse::OcclusionCourse(const OcclusionProtocol& p) : p_(p) {
  s_end_ = p.sto2_floor + (p.sto2_baseline - p.sto2_floor) * std::exp(-p.occlusion_s / p.tau_desat_s);
  thb_end_ = p.thb_occlusion_rise * (1.0 - std::exp(-p.occlusion_s / 60.0));
  // g(τ) = (1 − e^{−τ/τu})·e^{−τ/τr} peaks at τ* = τu·ln(1 + τr/τu).
  g_max_ = g(p.tau_up_s * std::log(1.0 + p.tau_recovery_s / p.tau_up_s));
  // Choose the hyperaemic amplitude H so that max S over the reperfusion equals the requested peak.
  const double target = std::min(p.sto2_baseline + p.overshoot, 0.95);
  auto peak_of = [&](double h) {
    double best = -1, best_tau = 0;
    for (double tau = 0; tau <= 200.0; tau += 0.05) {
      const double s =
          p.sto2_baseline + (s_end_ - p.sto2_baseline) * std::exp(-tau / p.tau_up_s) + h * g(tau);
      if (s > best) {
        best = s;
        best_tau = tau;
      }
    }
    return std::pair<double, double>(best, best_tau);
  };
  double lo = 0.0, hi = 2.0;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (peak_of(mid).first < target ? lo : hi) = mid;
  }
  h_ = 0.5 * (lo + hi);
  const auto pk = peak_of(h_);
  peak_s_ = pk.first;
  peak_tau_ = pk.second;
}

double OcclusionCourse::g(double tau) const {
  return (1.0 - std::exp(-tau / p_.tau_up_s)) * std::exp(-tau / p_.tau_recovery_s);
}

double OcclusionCourse::sto2(double t) const {
  const double vaso = p_.vasomotion_amplitude * std::sin(2.0 * M_PI * t / p_.vasomotion_period_s);
  double s;
  if (t < p_.baseline_s) {
    s = p_.sto2_baseline;
  } else if (t < p_.baseline_s + p_.occlusion_s) {
    const double tau = t - p_.baseline_s;
    s = p_.sto2_floor + (p_.sto2_baseline - p_.sto2_floor) * std::exp(-tau / p_.tau_desat_s);
  } else {
    const double tau = t - p_.baseline_s - p_.occlusion_s;
    s = p_.sto2_baseline + (s_end_ - p_.sto2_baseline) * std::exp(-tau / p_.tau_up_s) + h_ * g(tau);
  }
  return std::clamp(s + vaso, 0.0, 1.0);
}

double OcclusionCourse::thb(double t) const {
  double f = 0.0;
  if (t >= p_.baseline_s && t < p_.baseline_s + p_.occlusion_s) {
    f = p_.thb_occlusion_rise * (1.0 - std::exp(-(t - p_.baseline_s) / 60.0));
  } else if (t >= p_.baseline_s + p_.occlusion_s) {
    const double tau = t - p_.baseline_s - p_.occlusion_s;
    f = thb_end_ * std::exp(-tau / p_.tau_up_s) + p_.thb_hyperaemia * g(tau) / g_max_;
  }
  return p_.thb_baseline_uM * (1.0 + f);
}

}  // namespace mvhsi::sim
