// SPDX-License-Identifier: Apache-2.0
// The counter-based random numbers the sensor noise is drawn from.
#include "sim/random.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mvhsi::sim {
namespace {

// The tabulated normal3 must give the same draws as the exact one to well below any DN step (1e-4 σ), and
// unit-normal moments (the noise tests of the renders assume the modelled variance).
TEST(Normal3Table, SameDrawsAsTheExactInverseAndStandardMoments) {
  const Normal3Table fast;
  double worst = 0, s = 0, s2 = 0, s4 = 0;
  constexpr int kKeys = 400000;
  for (int k = 0; k < kKeys; ++k) {
    double a[3], b[3];
    normal3(hashKey(11, 0xD51A, uint64_t(k)), a);
    fast(hashKey(11, 0xD51A, uint64_t(k)), b);
    for (int i = 0; i < 3; ++i) {
      worst = std::max(worst, std::abs(a[i] - b[i]));
      s += b[i], s2 += b[i] * b[i], s4 += b[i] * b[i] * b[i] * b[i];
    }
  }
  const double n = 3.0 * kKeys;
  EXPECT_LT(worst, 1e-4);
  EXPECT_NEAR(s / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(s2 / n, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(s4 / n, 3.0, 5.0 * std::sqrt(96.0 / n));  // kurtosis of a normal; Var(z⁴) = 105 − 9
}

}  // namespace
}  // namespace mvhsi::sim
