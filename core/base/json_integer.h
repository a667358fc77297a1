// SPDX-License-Identifier: Apache-2.0
// Whether a JSON number is an integer a C++ type holds. nlohmann's get<T>() converts any number with a plain
// cast, so 1e60 or 2.5 read into an integer is undefined or silently truncated (found by fuzzing). Header
// only: its users link nlohmann_json themselves.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <type_traits>

namespace mvhsi {

// Whether `v` is an integer JSON number (2.0 counts: some writers emit integral values as floats) that T
// holds. Not a number: true, so that get<T>() reports the wrong type in the caller's words.
template <typename T>
bool integerFits(const nlohmann::json& v) {
  if (v.is_number_unsigned())
    return v.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<T>::max());
  if (v.is_number_integer()) {
    const int64_t i = v.get<int64_t>();
    if constexpr (std::is_unsigned_v<T>)
      return i >= 0 && static_cast<uint64_t>(i) <= std::numeric_limits<T>::max();
    else
      return i >= std::numeric_limits<T>::min() && i <= std::numeric_limits<T>::max();
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    // 2^63 and 2^64 are exact doubles; the half-open bounds keep every accepted value convertible.
    const double lo = static_cast<double>(std::numeric_limits<T>::min());
    const double hi = static_cast<double>(std::numeric_limits<T>::max()) + 1.0;
    return d == std::floor(d) && d >= lo && d < hi;
  }
  return true;
}

}  // namespace mvhsi
