// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/vertex_kinetics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <unordered_map>

namespace mvhsi::oximetry {

namespace {

// The union of the captures' keys, ascending, and each key's row.
std::unordered_map<uint32_t, size_t> rows(const std::vector<SurfaceSample>& captures,
                                          std::vector<uint32_t>& keys) {
  for (const SurfaceSample& c : captures) keys.insert(keys.end(), c.keys.begin(), c.keys.end());
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  std::unordered_map<uint32_t, size_t> row;
  row.reserve(keys.size());
  for (size_t i = 0; i < keys.size(); ++i) row.emplace(keys[i], i);
  return row;
}

double percentile(const std::vector<double>& sorted, double p) {
  const double x = p * double(sorted.size() - 1);
  const size_t i = size_t(std::floor(x));
  const size_t j = std::min(i + 1, sorted.size() - 1);
  return sorted[i] + (x - double(i)) * (sorted[j] - sorted[i]);
}

}  // namespace

VertexKinetics vertexKinetics(const std::vector<SurfaceSample>& captures, const OcclusionPhases& phases,
                              int min_samples) {
  std::vector<size_t> order(captures.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return captures[a].t_s < captures[b].t_s; });
  std::vector<uint32_t> keys;
  const auto row = rows(captures, keys);
  // One row of StO2 per vertex, one column per capture in time order: dense, so a run of tens of captures of
  // a few hundred thousand vertices stays at a few bytes per value.
  const size_t n = captures.size();
  std::vector<float> table(keys.size() * n, std::numeric_limits<float>::quiet_NaN());
  for (size_t col = 0; col < n; ++col) {
    const SurfaceSample& c = captures[order[col]];
    for (size_t i = 0; i < c.keys.size() && i < c.sto2_pct.size(); ++i)
      table[row.at(c.keys[i]) * n + col] = c.sto2_pct[i];
  }
  VertexKinetics out;
  std::vector<StO2Sample> series;
  for (size_t r = 0; r < keys.size(); ++r) {
    series.clear();
    for (size_t col = 0; col < n; ++col)
      if (std::isfinite(table[r * n + col])) series.push_back({captures[order[col]].t_s, table[r * n + col]});
    if (int(series.size()) < min_samples) continue;
    out.keys.push_back(keys[r]);
    out.kinetics.push_back(occlusionKinetics(series, phases));
  }
  return out;
}

nlohmann::json summarise(const VertexKinetics& k) {
  nlohmann::json j = {{"count", k.keys.size()}};
  std::vector<double> v;
  for (const KineticsFigure& f : kineticsFigures()) {
    v.clear();
    for (const OcclusionKinetics& x : k.kinetics)
      if (const auto& value = x.*f.value) v.push_back(*value);
    if (v.empty()) {
      j[f.key] = nullptr;
      continue;
    }
    std::sort(v.begin(), v.end());
    const double p25 = percentile(v, 0.25), p75 = percentile(v, 0.75);
    j[f.key] = {{"vertices", v.size()},
                {"median", percentile(v, 0.5)},
                {"p25", p25},
                {"p75", p75},
                {"iqr", p75 - p25}};
  }
  return j;
}

}  // namespace mvhsi::oximetry
