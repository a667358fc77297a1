// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/calibration.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstdint>

namespace mvhsi::oximetry {
namespace {

constexpr int kSteps = 100;  // true StO2 grid: 0, 0.01, …, 1
constexpr int kLut = 4096;   // uniform grid over the estimate for fast application
// log10 of a positive normal float: the exponent plus log2 of the mantissa from a 256-cell table, linearly
// interpolated (error < 1e-6 decades, far below the conditioned grid's 0.03-decade cells). Per pixel of a
// 1.4 Mpx map, std::log10 in double would be most of the curve's cost (about three times the map's time).
class FastLog10 {
 public:
  FastLog10() {
    for (size_t i = 0; i < log2_mantissa_.size(); ++i)
      log2_mantissa_[i] = static_cast<float>(std::log2(1.0 + i / 256.0));
  }
  float operator()(float x) const {  // x ≥ FLT_MIN and finite
    const uint32_t bits = std::bit_cast<uint32_t>(x);
    const int exponent = static_cast<int>(bits >> 23) - 127;
    const uint32_t mantissa = bits & 0x7fffffu;
    const uint32_t cell = mantissa >> 15;
    const float f = static_cast<float>(mantissa & 0x7fffu) * (1.0f / 32768.0f);
    const float l2 = static_cast<float>(exponent) + log2_mantissa_[cell] +
                     f * (log2_mantissa_[cell + 1] - log2_mantissa_[cell]);
    return l2 * 0.301029995664f;
  }

 private:
  std::array<float, 257> log2_mantissa_{};
};

constexpr int kCondS = 200;         // conditioned grid: Ŝ steps over [0, 1]
constexpr int kCondC = 96;          // conditioned grid: log10 c·L steps
constexpr double kCondSigma = 0.1;  // decades

}  // namespace

double internalReflectionA(double n) {
  const double r_id = -1.440 / (n * n) + 0.710 / n + 0.668 + 0.0636 * n;
  return (1.0 + r_id) / (1.0 - r_id);
}

double diffuseReflectance(double mua, double musp, double n) {
  const double A = internalReflectionA(n);
  const double albedo = musp / (mua + musp);
  const double s = std::sqrt(3.0 * (1.0 - albedo));
  return 0.5 * albedo * (1.0 + std::exp(-4.0 / 3.0 * A * s)) * std::exp(-s);
}

double deltaP1Reflectance(double mua, double musp, double n, double g) {
  // 1-D δ-P1 for a broad beam of unit irradiance entering the tissue (specular reflection at entry excluded,
  // as in Farrell's R). δ-Eddington similarity: µs* = µs(1 − g²), g* = g/(1 + g); µtr = µa + µs′. Collimated
  // fluence e^{−µt* z}; diffuse fluence φ = C e^{−µeff z} + α e^{−µt* z} solves φ″ − µeff² φ = −3µs*(µtr + g*
  // µt*) e^{−µt* z}; diffuse flux j = −D(φ′ − 3 g* µs* e^{−µt* z}), D = 1/(3µtr); partial-current boundary
  // φ(0) = −2A j(0) with Groenhuis' A; R = −j(0). With g = 0 this reduces to the extended-source diffusion
  // result R = a′ / (1 + 2A(1 − a′) + (1 + 2A/3)√(3(1 − a′))).
  const double A = internalReflectionA(n);
  const double mus_star = musp * (1.0 + g);  // µs(1 − g²) with µs = µs′/(1 − g)
  const double g_star = g / (1.0 + g);
  const double mut_star = mua + mus_star;
  const double mutr = mua + musp;
  const double D = 1.0 / (3.0 * mutr);
  const double mueff = std::sqrt(3.0 * mua * mutr);
  const double alpha = 3.0 * mus_star * (mutr + g_star * mut_star) / (mueff * mueff - mut_star * mut_star);
  const double C = -(alpha * (1.0 + 2.0 * A * D * mut_star) + 6.0 * A * D * g_star * mus_star) /
                   (1.0 + 2.0 * A * D * mueff);
  return -D * (mueff * C + mut_star * alpha + 3.0 * g_star * mus_star);
}

double DiffusionPrior::reflectance(double mua, double musp) const {
  return approximation == Approximation::kDeltaP1
             ? deltaP1Reflectance(mua, musp, refractive_index, anisotropy_g)
             : diffuseReflectance(mua, musp, refractive_index);
}

Sto2Calibration Sto2Calibration::none() { return {}; }

// Estimate and log10 c·L of each prior member at true StO2 k/100.
struct Sto2Calibration::PriorCurves {
  std::vector<std::vector<double>> est, lcl;  // [member][k]
};

namespace {

using PriorCurves = Sto2Calibration::PriorCurves;

StatusOr<PriorCurves> simulatePrior(const OximetryModel& model, const spectral::ExtinctionTable& table,
                                    const DiffusionPrior& prior) {
  // Fine-grid passbands of the model's bands (delta when the FWHM is 0, as the model then assumes).
  struct Sample {
    double w, e_hbo2, e_hb, scatter_ratio;  // scatter_ratio = λ/500
    std::vector<double> scatter;            // (λ/500)^−b for each prior scatter power
  };
  const int n = model.bandCount();
  std::vector<std::vector<Sample>> bands(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double c = model.wavelengthsNm()[static_cast<size_t>(k)],
                 f = model.fwhmsNm()[static_cast<size_t>(k)];
    auto& b = bands[static_cast<size_t>(k)];
    if (f <= 0.0) {
      b.push_back({1.0, table.hbo2(c), table.hb(c), c / 500.0, {}});
      continue;
    }
    const double sigma = f / (2.0 * std::sqrt(2.0 * std::log(2.0)));
    double sum = 0.0;
    for (double nm = c - 3.0 * f; nm <= c + 3.0 * f + 1e-9; nm += 0.5) {
      const double w = std::exp(-0.5 * std::pow((nm - c) / sigma, 2.0));
      b.push_back({w, table.hbo2(nm), table.hb(nm), nm / 500.0, {}});
      sum += w;
    }
    for (auto& s : b) s.w /= sum;
  }
  for (auto& b : bands) {
    for (auto& s : b) {
      for (double power : prior.scatter_power) s.scatter.push_back(std::pow(s.scatter_ratio, -power));
    }
  }
  PriorCurves out;
  std::vector<double> R(static_cast<size_t>(n));
  for (double thb : prior.thb_uM) {
    for (double musp500 : prior.musp_500_per_cm) {
      for (size_t pi = 0; pi < prior.scatter_power.size(); ++pi) {
        for (double bg : prior.background_mua_per_cm) {
          std::vector<double> est(kSteps + 1), lcl(kSteps + 1);
          bool ok = true;
          for (int step = 0; step <= kSteps && ok; ++step) {
            const double S = step / static_cast<double>(kSteps);
            for (int k = 0; k < n; ++k) {
              double r = 0.0;
              for (const Sample& s : bands[static_cast<size_t>(k)]) {
                const double mua = std::log(10.0) * thb * 1e-6 * (S * s.e_hbo2 + (1.0 - S) * s.e_hb) + bg;
                r += s.w * prior.reflectance(mua, musp500 * s.scatter[pi]);
              }
              R[static_cast<size_t>(k)] = r;
            }
            const auto fit = model.fitReflectance(R.data());
            ok = fit.valid && fit.thb > 0.0;
            est[static_cast<size_t>(step)] = fit.sto2;
            lcl[static_cast<size_t>(step)] = ok ? std::log10(fit.thb) : 0.0;
          }
          if (!ok) continue;  // a member the fit cannot see (too little blood): not part of the curve
          out.est.push_back(std::move(est));
          out.lcl.push_back(std::move(lcl));
        }
      }
    }
  }
  if (out.est.empty()) {
    return absl::InternalError(
        fmt::format("StO2 calibration: no valid fit of the diffusion model for {}", model.describe()));
  }
  return out;
}

}  // namespace

DiffusionPrior DiffusionPrior::wide() {
  DiffusionPrior p;
  p.thb_uM = {10, 20, 35, 50, 75, 100, 150};
  p.musp_500_per_cm = {10, 15, 20, 30, 45, 60};
  p.scatter_power = {0.7, 1.0, 1.3, 1.6};
  p.background_mua_per_cm = {0.0, 0.3};
  return p;
}

StatusOr<Sto2Calibration> Sto2Calibration::diffusion(const OximetryModel& model,
                                                     const spectral::ExtinctionTable& table,
                                                     const DiffusionPrior& prior) {
  MVHSI_ASSIGN_OR_RETURN(const PriorCurves curves, simulatePrior(model, table, prior));
  return medianCurve(curves, model);
}

StatusOr<Sto2Calibration> Sto2Calibration::medianCurve(const PriorCurves& curves,
                                                       const OximetryModel& model) {
  Sto2Calibration cal;
  cal.estimate_.resize(kSteps + 1);
  for (int step = 0; step <= kSteps; ++step) {
    std::vector<double> est;
    for (const auto& e : curves.est) est.push_back(e[static_cast<size_t>(step)]);
    std::sort(est.begin(), est.end());
    cal.estimate_[static_cast<size_t>(step)] = est[est.size() / 2];
    cal.spread_pp_ = std::max(cal.spread_pp_, 100.0 * (est.back() - est.front()));
  }
  // Monotone by construction for a band set that can rank saturations; tiny wiggles (< 0.1 pp) are levelled.
  for (int k = 1; k <= kSteps; ++k) {
    double& e = cal.estimate_[static_cast<size_t>(k)];
    const double prev = cal.estimate_[static_cast<size_t>(k - 1)];
    if (e < prev - 1e-3) {
      return absl::InternalError(
          fmt::format("StO2 calibration: the estimate falls from {:.3f} to {:.3f} between true StO2 {:.2f} "
                      "and {:.2f} for {}: "
                      "this band set cannot rank saturations in a scattering medium",
                      prev, e, (k - 1) / 100.0, k / 100.0, model.describe()));
    }
    e = std::max(e, prev);
  }
  return cal;
}

StatusOr<Sto2Calibration> Sto2Calibration::conditioned(const OximetryModel& model,
                                                       const spectral::ExtinctionTable& table,
                                                       const DiffusionPrior& prior) {
  MVHSI_ASSIGN_OR_RETURN(PriorCurves curves, simulatePrior(model, table, prior));
  MVHSI_ASSIGN_OR_RETURN(Sto2Calibration cal, medianCurve(curves, model));
  double lo = 1e9, hi = -1e9;
  for (auto& e : curves.est) {
    for (int k = 1; k <= kSteps; ++k)
      e[static_cast<size_t>(k)] = std::max(e[static_cast<size_t>(k)], e[static_cast<size_t>(k - 1)]);
  }
  for (const auto& l : curves.lcl) {
    for (double v : l) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  cal.lcl_min_ = lo - 0.3;
  cal.lcl_max_ = hi + 0.3;
  cal.lut2_.resize(static_cast<size_t>(kCondS + 1) * (kCondC + 1));
  const size_t members = curves.est.size();
  std::vector<double> sp(members), lp(members);
  for (int i = 0; i <= kCondS; ++i) {
    const double e = i / static_cast<double>(kCondS);
    // Each member's implied StO2 and predicted log c·L at this estimate.
    for (size_t p = 0; p < members; ++p) {
      const auto& t = curves.est[p];
      const auto& l = curves.lcl[p];
      if (e <= t.front()) {
        sp[p] = 0.0;
        lp[p] = l.front();
      } else if (e >= t.back()) {
        sp[p] = 1.0;
        lp[p] = l.back();
      } else {
        const size_t k = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), e) - t.begin());
        const double span = t[k] - t[k - 1];
        const double f = span > 0.0 ? (e - t[k - 1]) / span : 0.0;
        sp[p] = (static_cast<double>(k - 1) + f) / kSteps;
        lp[p] = l[k - 1] + f * (l[k] - l[k - 1]);
      }
    }
    for (int j = 0; j <= kCondC; ++j) {
      const double c = cal.lcl_min_ + (cal.lcl_max_ - cal.lcl_min_) * j / kCondC;
      double best = -1e300;
      for (size_t p = 0; p < members; ++p)
        best = std::max(best, -0.5 * std::pow((c - lp[p]) / kCondSigma, 2.0));
      double sw = 0.0, s = 0.0;
      for (size_t p = 0; p < members; ++p) {
        const double w = std::exp(-0.5 * std::pow((c - lp[p]) / kCondSigma, 2.0) - best);
        sw += w;
        s += w * sp[p];
      }
      cal.lut2_[static_cast<size_t>(i) * (kCondC + 1) + static_cast<size_t>(j)] = static_cast<float>(s / sw);
    }
  }
  return cal;
}

double Sto2Calibration::apply(double e) const {
  if (!enabled() || !std::isfinite(e)) return e;
  const auto& t = estimate_;
  if (e <= t.front()) return 0.0;
  if (e >= t.back()) return 1.0;
  const auto it = std::upper_bound(t.begin(), t.end(), e);  // first entry > e
  const size_t k = static_cast<size_t>(it - t.begin());     // t[k−1] ≤ e < t[k]
  const double span = t[k] - t[k - 1];
  const double f = span > 0.0 ? (e - t[k - 1]) / span : 0.0;
  return (static_cast<double>(k - 1) + f) / kSteps;
}

double Sto2Calibration::apply(double e, double thb) const {
  if (!isConditioned() || !std::isfinite(e) || !(thb > 0.0)) return apply(e);
  const double u = std::clamp(e, 0.0, 1.0) * kCondS;
  const double v = std::clamp((std::log10(thb) - lcl_min_) / (lcl_max_ - lcl_min_), 0.0, 1.0) * kCondC;
  const int i = std::min(static_cast<int>(u), kCondS - 1), j = std::min(static_cast<int>(v), kCondC - 1);
  const double a = u - i, b = v - j;
  const float* r0 = &lut2_[static_cast<size_t>(i) * (kCondC + 1) + static_cast<size_t>(j)];
  const float* r1 = r0 + (kCondC + 1);
  return (1 - a) * ((1 - b) * r0[0] + b * r0[1]) + a * ((1 - b) * r1[0] + b * r1[1]);
}

void Sto2Calibration::applyInPlace(cv::Mat& sto2, const cv::Mat& thb_um_cm) const {
  if (!isConditioned() || thb_um_cm.size() != sto2.size() || thb_um_cm.type() != CV_32F) {
    applyInPlace(sto2);
    return;
  }
  // apply(e, thb) in float with a fast log10; the same bilinear lookup on the same grid.
  static const FastLog10 log10f_fast;
  const float l0 = static_cast<float>(lcl_min_ + 6.0);  // the map is in µM·cm, the grid in M·cm
  const float scale_c = static_cast<float>(kCondC / (lcl_max_ - lcl_min_));
  const float* lut = lut2_.data();
  cv::parallel_for_(cv::Range(0, sto2.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      float* p = sto2.ptr<float>(y);
      const float* t = thb_um_cm.ptr<float>(y);
      for (int x = 0; x < sto2.cols; ++x) {
        const float e = p[x], thb = t[x];
        if (!std::isfinite(e)) continue;
        if (!(thb >= FLT_MIN) || !std::isfinite(thb)) {
          p[x] = static_cast<float>(apply(e));
          continue;
        }
        const float u = std::clamp(e, 0.0f, 1.0f) * kCondS;
        const float v = std::clamp((log10f_fast(thb) - l0) * scale_c, 0.0f, static_cast<float>(kCondC));
        const int i = std::min(static_cast<int>(u), kCondS - 1),
                  j = std::min(static_cast<int>(v), kCondC - 1);
        const float a = u - static_cast<float>(i), b = v - static_cast<float>(j);
        const float* r0 = lut + static_cast<size_t>(i) * (kCondC + 1) + static_cast<size_t>(j);
        const float* r1 = r0 + (kCondC + 1);
        p[x] = (1 - a) * ((1 - b) * r0[0] + b * r0[1]) + a * ((1 - b) * r1[0] + b * r1[1]);
      }
    }
  });
}

void Sto2Calibration::applyInPlace(cv::Mat& sto2) const {
  if (!enabled()) return;
  // Uniform table over the estimate 0..1 so each pixel is one interpolation.
  std::vector<float> lut(kLut + 1);
  for (int i = 0; i <= kLut; ++i)
    lut[static_cast<size_t>(i)] = static_cast<float>(apply(i / static_cast<double>(kLut)));
  cv::parallel_for_(cv::Range(0, sto2.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      float* p = sto2.ptr<float>(y);
      for (int x = 0; x < sto2.cols; ++x) {
        const float v = p[x];
        if (!std::isfinite(v)) continue;
        const float u = std::clamp(v, 0.0f, 1.0f) * kLut;
        const int i = std::min(static_cast<int>(u), kLut - 1);
        const float f = u - static_cast<float>(i);
        p[x] =
            lut[static_cast<size_t>(i)] + f * (lut[static_cast<size_t>(i + 1)] - lut[static_cast<size_t>(i)]);
      }
    }
  });
}

}  // namespace mvhsi::oximetry
