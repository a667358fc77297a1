// SPDX-License-Identifier: Apache-2.0
// Counter-based random numbers: every value is a pure function of (seed, stream, index), so renders are
// bit-identical for a seed whatever the thread partition.
#pragma once

#include <cmath>
#include <cstdint>

namespace mvhsi::sim {

inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

inline uint64_t hashKey(uint64_t seed, uint64_t stream, uint64_t index) {
  return splitmix64(splitmix64(seed ^ (stream * 0xD1B54A32D192ED03ull)) ^ index);
}

// Uniform in (0, 1), never 0 or 1.
inline double uniformOpen(uint64_t bits) { return (double(bits >> 11) + 0.5) * (1.0 / 9007199254740992.0); }

// Standard normal pair from one 64-bit key (Box–Muller on two 32-bit halves, 2^-32 resolution is far
// finer than any noise level used here).
inline void normalPair(uint64_t key, double* a, double* b) {
  const uint64_t h = splitmix64(key);
  const double u1 = (double(h >> 32) + 0.5) * (1.0 / 4294967296.0);
  const double u2 = (double(h & 0xFFFFFFFFull) + 0.5) * (1.0 / 4294967296.0);
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double phi = 6.283185307179586 * u2;
  *a = r * std::cos(phi);
  *b = r * std::sin(phi);
}

// Sequential generator for scene construction (poses, textures): splitmix64 stream.
class SplitMix {
 public:
  explicit SplitMix(uint64_t seed) : state_(seed) {}
  uint64_t next() { return splitmix64(state_++ * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull); }
  double uniform() { return uniformOpen(next()); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() {
    double a, b;
    normalPair(next(), &a, &b);
    return a;
  }

 private:
  uint64_t state_;
};

}  // namespace mvhsi::sim
