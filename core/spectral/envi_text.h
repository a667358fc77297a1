// SPDX-License-Identifier: Apache-2.0
// The text of ENVI headers (envi_header.cpp parses it, envi.cpp reads the project's own keys from it): the
// tokenising helpers and the data-type table both need. Internal to core/spectral.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::spectral::envi {

std::string_view trim(std::string_view s);
// Lower-case with runs of whitespace collapsed to one space: "Wavelength  Units" → "wavelength units".
std::string normaliseKey(std::string_view key);
std::string lower(std::string_view s);
bool parseDouble(std::string_view s, double* out);
bool parseInt(std::string_view s, long long* out);

// A header value and the line it starts on.
struct Entry {
  std::string value;
  int line = 0;
};

Status headerError(std::string_view source, int line, std::string_view key, std::string_view what);
// A comma-separated list of numbers (a trailing comma is tolerated).
StatusOr<std::vector<double>> parseList(std::string_view source, const std::string& key, const Entry& e);
// Bytes of one sample of an ENVI `data type`; 0 for the types not supported.
size_t bytesPerSample(int data_type);
// Unit factor to nm for a `wavelength units` value; 0 for "not a length" (index/unknown), −1 for wavenumber.
double unitToNm(const std::string& units);

}  // namespace mvhsi::spectral::envi
