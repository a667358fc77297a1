// SPDX-License-Identifier: Apache-2.0
// A small structure-unaware mutator for the replay driver's bounded run (`--mutations N`): the moves
// libFuzzer makes most (bit flips, interesting bytes, erased / inserted / duplicated ranges, splices of two
// inputs, truncation) plus one aimed at text formats: a number replaced by an extreme one. Not
// coverage-guided; it is there so that every CI run tries inputs no one wrote down, reproducibly (a fixed
// seed).
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace mvhsi::fuzz {

class Mutator {
 public:
  explicit Mutator(uint64_t seed) : rng_(seed) {}
  // A mutant of `base`, sometimes spliced with `other`; 1–4 moves, at most kMaxSize bytes.
  std::string mutate(const std::string& base, const std::string& other);

  static constexpr size_t kMaxSize = 64 * 1024;

 private:
  size_t below(size_t n) { return n == 0 ? 0 : std::uniform_int_distribution<size_t>(0, n - 1)(rng_); }
  void move(std::string& s, const std::string& other);
  void replaceNumber(std::string& s);

  std::mt19937_64 rng_;
};

}  // namespace mvhsi::fuzz
