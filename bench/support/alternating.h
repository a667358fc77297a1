// SPDX-License-Identifier: Apache-2.0
// Timing a stage against a baseline in the same run: both are timed in every iteration, alternately and
// with the order swapped each time (so machine load, frequency changes and cache warmth hit both alike),
// and the benchmark reports both medians and their ratio — the figure the speed goals are stated in.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

namespace mvhsi::bench {

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// `measured()` returns false after calling state.SkipWithError (the run stops); `baseline()` returns nothing.
// Counters: "<measured_name>_ms", "<baseline_name>_ms" (medians) and "ratio" = measured / baseline; the
// iteration time is the measured stage's (use ->UseManualTime()).
template <class Measured, class Baseline>
void timeAlternately(benchmark::State& state, const std::string& measured_name, Measured&& measured,
                     const std::string& baseline_name, Baseline&& baseline) {
  using Clock = std::chrono::steady_clock;
  std::vector<double> t_measured, t_baseline;
  bool measured_first = true;
  for (auto _ : state) {
    double tm = 0, tb = 0;
    for (int k = 0; k < 2; ++k) {
      const bool do_measured = (k == 0) == measured_first;
      const auto a = Clock::now();
      if (do_measured) {
        if (!measured()) return;
      } else {
        baseline();
      }
      (do_measured ? tm : tb) = std::chrono::duration<double>(Clock::now() - a).count();
    }
    measured_first = !measured_first;
    t_measured.push_back(tm);
    t_baseline.push_back(tb);
    state.SetIterationTime(tm);
  }
  state.counters[measured_name + "_ms"] = 1e3 * median(t_measured);
  state.counters[baseline_name + "_ms"] = 1e3 * median(t_baseline);
  state.counters["ratio"] = median(t_measured) / median(t_baseline);
}

}  // namespace mvhsi::bench
