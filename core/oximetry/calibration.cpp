// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/calibration.h"

#include <algorithm>
#include <cmath>

namespace mvhsi::oximetry {
namespace {

constexpr int kSteps = 100;  // true StO2 grid: 0, 0.01, …, 1
constexpr int kLut = 4096;   // uniform grid over the estimate for fast application

}  // namespace

double diffuseReflectance(double mua, double musp, double n) {
  // Groenhuis et al. (1983) internal reflection; A = (1 + r_id)/(1 − r_id).
  const double r_id = -1.440 / (n * n) + 0.710 / n + 0.668 + 0.0636 * n;
  const double A = (1.0 + r_id) / (1.0 - r_id);
  const double albedo = musp / (mua + musp);
  const double s = std::sqrt(3.0 * (1.0 - albedo));
  return 0.5 * albedo * (1.0 + std::exp(-4.0 / 3.0 * A * s)) * std::exp(-s);
}

Sto2Calibration Sto2Calibration::none() { return {}; }

StatusOr<Sto2Calibration> Sto2Calibration::diffusion(const OximetryModel& model, const spectral::ExtinctionTable& table,
                                                     const DiffusionPrior& prior) {
  // Fine-grid passbands of the model's bands (delta when the FWHM is 0, as the model then assumes).
  struct Sample {
    double w, e_hbo2, e_hb, scatter_ratio;  // scatter_ratio = λ/500
    std::vector<double> scatter;            // (λ/500)^−b for each prior scatter power
  };
  const int n = model.bandCount();
  std::vector<std::vector<Sample>> bands(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double c = model.wavelengthsNm()[static_cast<size_t>(k)], f = model.fwhmsNm()[static_cast<size_t>(k)];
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
  Sto2Calibration cal;
  cal.estimate_.resize(kSteps + 1);
  std::vector<double> R(static_cast<size_t>(n));
  for (int step = 0; step <= kSteps; ++step) {
    const double S = step / static_cast<double>(kSteps);
    std::vector<double> est;
    for (double thb : prior.thb_uM) {
      for (double musp500 : prior.musp_500_per_cm) {
        for (size_t pi = 0; pi < prior.scatter_power.size(); ++pi) {
          for (double bg : prior.background_mua_per_cm) {
            for (int k = 0; k < n; ++k) {
              double r = 0.0;
              for (const Sample& s : bands[static_cast<size_t>(k)]) {
                const double mua = std::log(10.0) * thb * 1e-6 * (S * s.e_hbo2 + (1.0 - S) * s.e_hb) + bg;
                r += s.w * diffuseReflectance(mua, musp500 * s.scatter[pi], prior.refractive_index);
              }
              R[static_cast<size_t>(k)] = r;
            }
            const auto fit = model.fitReflectance(R.data());
            if (fit.valid) est.push_back(fit.sto2);
          }
        }
      }
    }
    if (est.empty()) {
      return absl::InternalError(
          fmt::format("StO2 calibration: no valid fit of the diffusion model at StO2 {:.2f} for {}", S, model.describe()));
    }
    std::sort(est.begin(), est.end());
    cal.estimate_[static_cast<size_t>(step)] = est[est.size() / 2];
    cal.spread_pp_ = std::max(cal.spread_pp_, 100.0 * (est.back() - est.front()));
  }
  // Monotone by construction for a band set that can rank saturations; tiny wiggles (< 0.1 pp) are levelled.
  for (int k = 1; k <= kSteps; ++k) {
    double& e = cal.estimate_[static_cast<size_t>(k)];
    const double prev = cal.estimate_[static_cast<size_t>(k - 1)];
    if (e < prev - 1e-3) {
      return absl::InternalError(fmt::format(
          "StO2 calibration: the estimate falls from {:.3f} to {:.3f} between true StO2 {:.2f} and {:.2f} for {}: "
          "this band set cannot rank saturations in a scattering medium",
          prev, e, (k - 1) / 100.0, k / 100.0, model.describe()));
    }
    e = std::max(e, prev);
  }
  return cal;
}

double Sto2Calibration::apply(double e) const {
  if (!enabled() || !std::isfinite(e)) return e;
  const auto& t = estimate_;
  if (e <= t.front()) return 0.0;
  if (e >= t.back()) return 1.0;
  const auto it = std::upper_bound(t.begin(), t.end(), e);  // first entry > e
  const size_t k = static_cast<size_t>(it - t.begin());    // t[k−1] ≤ e < t[k]
  const double span = t[k] - t[k - 1];
  const double f = span > 0.0 ? (e - t[k - 1]) / span : 0.0;
  return (static_cast<double>(k - 1) + f) / kSteps;
}

void Sto2Calibration::applyInPlace(cv::Mat& sto2) const {
  if (!enabled()) return;
  // Uniform table over the estimate 0..1 so each pixel is one interpolation.
  std::vector<float> lut(kLut + 1);
  for (int i = 0; i <= kLut; ++i) lut[static_cast<size_t>(i)] = static_cast<float>(apply(i / static_cast<double>(kLut)));
  cv::parallel_for_(cv::Range(0, sto2.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      float* p = sto2.ptr<float>(y);
      for (int x = 0; x < sto2.cols; ++x) {
        const float v = p[x];
        if (!std::isfinite(v)) continue;
        const float u = std::clamp(v, 0.0f, 1.0f) * kLut;
        const int i = std::min(static_cast<int>(u), kLut - 1);
        const float f = u - static_cast<float>(i);
        p[x] = lut[static_cast<size_t>(i)] + f * (lut[static_cast<size_t>(i + 1)] - lut[static_cast<size_t>(i)]);
      }
    }
  });
}

}  // namespace mvhsi::oximetry
