// SPDX-License-Identifier: Apache-2.0
// A status code as text where it crosses a process or file boundary (the processing worker's done line, the
// catalogue): the canonical names absl::StatusCodeToString gives ("FAILED_PRECONDITION").
#pragma once

#include <absl/status/status.h>

#include <optional>
#include <string_view>

namespace mvhsi {

// The code named `name`; nullopt for any other text.
inline std::optional<absl::StatusCode> statusCodeFromName(std::string_view name) {
  for (int c = 0; c <= 16; ++c)
    if (absl::StatusCodeToString(static_cast<absl::StatusCode>(c)) == name)
      return static_cast<absl::StatusCode>(c);
  return std::nullopt;
}

}  // namespace mvhsi
