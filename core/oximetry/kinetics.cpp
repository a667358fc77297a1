// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/kinetics.h"

#include <algorithm>

namespace mvhsi::oximetry {

namespace {

using Samples = std::vector<StO2Sample>;

Samples between(const Samples& s, double from, double to) {
  Samples out;
  for (const StO2Sample& x : s)
    if (x.t_s >= from && x.t_s < to) out.push_back(x);
  return out;
}

// Least-squares slope in %/min; empty with fewer than two distinct times.
std::optional<double> slopePerMin(const Samples& s) {
  if (s.size() < 2) return std::nullopt;
  double mt = 0, my = 0;
  for (const auto& x : s) {
    mt += x.t_s;
    my += x.sto2_pct;
  }
  mt /= double(s.size());
  my /= double(s.size());
  double num = 0, den = 0;
  for (const auto& x : s) {
    num += (x.t_s - mt) * (x.sto2_pct - my);
    den += (x.t_s - mt) * (x.t_s - mt);
  }
  if (den <= 0) return std::nullopt;
  return 60 * num / den;
}

// ∫ f(StO2) dt by trapezoids over consecutive samples.
template <typename F>
double area(const Samples& s, F f) {
  double a = 0;
  for (size_t i = 1; i < s.size(); ++i)
    a += 0.5 * (f(s[i - 1].sto2_pct) + f(s[i].sto2_pct)) * (s[i].t_s - s[i - 1].t_s);
  return a;
}

// First time (linear interpolation) at which the series, starting at `from`, reaches `level`.
std::optional<double> firstReaching(const Samples& s, double level) {
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i].sto2_pct < level) continue;
    if (i == 0) return s[0].t_s;
    const StO2Sample& a = s[i - 1];
    const StO2Sample& b = s[i];
    return a.t_s + (level - a.sto2_pct) / (b.sto2_pct - a.sto2_pct) * (b.t_s - a.t_s);
  }
  return std::nullopt;
}

}  // namespace

OcclusionKinetics occlusionKinetics(const Samples& samples, const OcclusionPhases& phases) {
  OcclusionKinetics k;
  k.samples = int(samples.size());
  const Samples base = between(samples, -1e300, phases.occlusion_start_s);
  const Samples occl = between(samples, phases.occlusion_start_s, phases.release_s);
  const Samples after = between(samples, phases.release_s, 1e300);
  if (!base.empty()) {
    double sum = 0;
    for (const auto& x : base) sum += x.sto2_pct;
    k.baseline_pct = sum / double(base.size());
  }
  k.desaturation_slope_pct_per_min = slopePerMin(occl);
  std::optional<StO2Sample> nadir;
  if (!occl.empty()) {
    nadir = *std::min_element(occl.begin(), occl.end(),
                              [](const auto& a, const auto& b) { return a.sto2_pct < b.sto2_pct; });
    k.nadir_pct = nadir->sto2_pct;
    k.time_to_nadir_s = nadir->t_s - phases.occlusion_start_s;
  }
  if (!after.empty()) {
    const auto peak = *std::max_element(after.begin(), after.end(),
                                        [](const auto& a, const auto& b) { return a.sto2_pct < b.sto2_pct; });
    k.peak_pct = peak.sto2_pct;
    k.time_to_peak_s = peak.t_s - phases.release_s;
    if (k.baseline_pct) k.overshoot_pct = peak.sto2_pct - *k.baseline_pct;
    Samples rise;
    if (nadir) rise.push_back(*nadir);
    for (const auto& x : after)
      if (x.t_s <= peak.t_s) rise.push_back(x);
    k.reperfusion_slope_pct_per_min = slopePerMin(rise);
  }
  if (k.baseline_pct) {
    const double b = *k.baseline_pct;
    if (occl.size() >= 2) k.ischaemic_area_pct_s = area(occl, [b](double v) { return b - v; });
    if (after.size() >= 2)
      k.hyperaemic_area_pct_s = area(after, [b](double v) { return std::max(0.0, v - b); });
    if (nadir && !after.empty() && b > nadir->sto2_pct) {
      Samples from_nadir = {*nadir};
      from_nadir.insert(from_nadir.end(), after.begin(), after.end());
      for (auto [fraction, out] :
           {std::pair{0.5, &k.time_to_50pct_recovery_s}, std::pair{0.95, &k.time_to_95pct_recovery_s}}) {
        const auto t = firstReaching(from_nadir, nadir->sto2_pct + fraction * (b - nadir->sto2_pct));
        if (t) *out = std::max(0.0, *t - phases.release_s);
      }
    }
  }
  return k;
}

const std::vector<KineticsFigure>& kineticsFigures() {
  using K = OcclusionKinetics;
  static const std::vector<KineticsFigure> figures = {
      {"baseline_sto2_pct", &K::baseline_pct},
      {"desaturation_slope_pct_per_min", &K::desaturation_slope_pct_per_min},
      {"nadir_sto2_pct", &K::nadir_pct},
      {"time_to_nadir_s", &K::time_to_nadir_s},
      {"reperfusion_slope_pct_per_min", &K::reperfusion_slope_pct_per_min},
      {"peak_sto2_pct", &K::peak_pct},
      {"time_to_peak_s", &K::time_to_peak_s},
      {"overshoot_pct", &K::overshoot_pct},
      {"time_to_50pct_recovery_s", &K::time_to_50pct_recovery_s},
      {"time_to_95pct_recovery_s", &K::time_to_95pct_recovery_s},
      {"ischaemic_area_pct_s", &K::ischaemic_area_pct_s},
      {"hyperaemic_area_pct_s", &K::hyperaemic_area_pct_s}};
  return figures;
}

nlohmann::json toJson(const OcclusionKinetics& k) {
  nlohmann::json j = {{"samples", k.samples}};
  for (const KineticsFigure& f : kineticsFigures()) {
    const std::optional<double>& x = k.*f.value;
    j[f.key] = x ? nlohmann::json(*x) : nlohmann::json(nullptr);
  }
  return j;
}

}  // namespace mvhsi::oximetry
