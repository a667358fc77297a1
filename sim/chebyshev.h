// SPDX-License-Identifier: Apache-2.0
// Chebyshev series on [-1, 1] evaluated by Clenshaw's recurrence — shared by the fitted reflectance curves
// (Farrell diffusion, sim/spectral_model.h; photon Monte Carlo, sim/tissue_mc.h). Templated on the scalar so
// the vectorised spectral kernels can evaluate it on SIMD lanes too.
#pragma once

#include <array>
#include <cstddef>

namespace mvhsi::sim {

// Σ_k c[k]·T_k(x) for x in [-1, 1].
template <typename T, std::size_t N>
T chebyshevSeries(const std::array<double, N>& c, T x) {
  static_assert(N >= 1);
  const T x2 = T(2) * x;
  T b1 = 0, b2 = 0;
  for (std::size_t k = N - 1; k >= 1; --k) {
    const T b0 = x2 * b1 - b2 + T(c[k]);
    b2 = b1;
    b1 = b0;
  }
  return x * b1 - b2 + T(c[0]);
}

}  // namespace mvhsi::sim
