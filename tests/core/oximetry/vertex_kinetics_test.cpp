// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/vertex_kinetics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace mvhsi::oximetry {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// 70 % for 60 s, falling 10 %/min to 50 % at the release (180 s), up 2 %/s to an 80 % peak 15 s later, then
// back to 70 %; `offset` shifts it, so each vertex has its own baseline, nadir and peak.
double course(double t, double offset) {
  double v = 0;
  if (t < 60)
    v = 70;
  else if (t < 180)
    v = 70 - (t - 60) / 6;
  else if (t < 195)
    v = 50 + 2 * (t - 180);
  else
    v = std::max(70.0, 80 - 0.25 * (t - 195));
  return v + offset;
}

const OcclusionPhases kPhases{60, 180};

// Captures every 10 s over 7 min; vertex (10, 20) follows course, (12, 20) course − 10; (14, 20) is in the
// first three captures only; (16, 20) is absent from every fourth capture and has no value in every fifth.
// The captures come shuffled and each lists its vertices in its own order, as separate meshes would.
std::vector<SurfaceSample> run() {
  std::vector<SurfaceSample> captures;
  for (int i = 0; i < 42; ++i) {
    const double t = 10.0 * i;
    SurfaceSample c{t, {}, {}};
    auto add = [&](uint32_t u, float v) {
      c.keys.push_back(vertexKey(u, 20));
      c.sto2_pct.push_back(v);
    };
    if (i % 4 != 0) add(16, i % 5 == 0 ? kNaN : float(course(t, 5)));
    add(12, float(course(t, -10)));
    add(10, float(course(t, 0)));
    if (i < 3) add(14, 60);
    captures.push_back(c);
  }
  std::shuffle(captures.begin(), captures.end(), std::mt19937(7));
  return captures;
}

// The per-ROI figures of the same series, for comparison.
OcclusionKinetics reference(double offset, bool (*keep)(int)) {
  std::vector<StO2Sample> s;
  for (int i = 0; i < 42; ++i)
    if (keep(i)) s.push_back({10.0 * i, double(float(course(10.0 * i, offset)))});
  return occlusionKinetics(s, kPhases);
}

TEST(VertexKineticsTest, EachVertexGetsTheKineticsOfItsOwnSeries) {
  const VertexKinetics k = vertexKinetics(run(), kPhases, 10);
  ASSERT_EQ(k.keys, (std::vector<uint32_t>{vertexKey(10, 20), vertexKey(12, 20), vertexKey(16, 20)}));
  const OcclusionKinetics a = k.kinetics[0], b = k.kinetics[1], d = k.kinetics[2];
  EXPECT_EQ(a.samples, 42);
  EXPECT_NEAR(*a.baseline_pct, 70, 1e-4);
  EXPECT_NEAR(*b.baseline_pct, 60, 1e-4);
  EXPECT_NEAR(*a.nadir_pct - *b.nadir_pct, 10, 1e-4);
  EXPECT_NEAR(*a.peak_pct, 78.75, 1e-4);  // the 200 s sample, 5 s after the true 80 % peak
  EXPECT_NEAR(*a.desaturation_slope_pct_per_min, -10, 1e-3);
  EXPECT_DOUBLE_EQ(*a.time_to_peak_s, 20);
  const OcclusionKinetics a_roi = reference(0, [](int) { return true; });
  for (const KineticsFigure& f : kineticsFigures()) {
    ASSERT_TRUE((a.*f.value).has_value()) << f.key;
    EXPECT_NEAR(*(a.*f.value), *(a_roi.*f.value), 1e-9) << f.key;
  }
  // The gappy vertex: its kinetics are those of the samples it has, not shifted by the missing ones.
  const OcclusionKinetics d_roi = reference(5, [](int i) { return i % 4 != 0 && i % 5 != 0; });
  EXPECT_EQ(d.samples, d_roi.samples);
  EXPECT_LT(d.samples, 42);
  for (const KineticsFigure& f : kineticsFigures()) {
    ASSERT_EQ((d.*f.value).has_value(), (d_roi.*f.value).has_value()) << f.key;
    if (d.*f.value) {
      EXPECT_NEAR(*(d.*f.value), *(d_roi.*f.value), 1e-9) << f.key;
    }
  }
}

TEST(VertexKineticsTest, VerticesInTooFewCapturesAreLeftOut) {
  EXPECT_EQ(vertexKinetics(run(), kPhases, 3).keys.size(), 4u);  // (14, 20) has exactly three
  EXPECT_EQ(vertexKinetics(run(), kPhases, 4).keys.size(), 3u);
  EXPECT_TRUE(vertexKinetics({}, kPhases, 1).keys.empty());
}

TEST(VertexKineticsTest, SummaryGivesMedianAndIqrOverTheVertices) {
  const nlohmann::json s = summarise(vertexKinetics(run(), kPhases, 10));
  EXPECT_EQ(s["count"], 3);
  // Baselines 70, 60 and 75 (the gappy vertex, +5): median 70, quartiles 65 and 72.5.
  EXPECT_NEAR(s["baseline_sto2_pct"]["median"].get<double>(), 70, 1e-4);
  EXPECT_NEAR(s["baseline_sto2_pct"]["p25"].get<double>(), 65, 1e-4);
  EXPECT_NEAR(s["baseline_sto2_pct"]["iqr"].get<double>(), 7.5, 1e-4);
  EXPECT_EQ(s["time_to_peak_s"]["vertices"], 3);
  EXPECT_TRUE(summarise(VertexKinetics{})["nadir_sto2_pct"].is_null());
}

}  // namespace
}  // namespace mvhsi::oximetry
