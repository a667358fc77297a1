// SPDX-License-Identifier: Apache-2.0
#include "core/spectral/envi_text.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <system_error>

namespace mvhsi::spectral::envi {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string normaliseKey(std::string_view key) {
  std::string out;
  bool space = false;
  for (char c : trim(key)) {
    if (std::isspace(static_cast<unsigned char>(c))) {
      space = true;
      continue;
    }
    if (space && !out.empty()) out += ' ';
    space = false;
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool parseDouble(std::string_view s, double* out) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size();
}

bool parseInt(std::string_view s, long long* out) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size();
}

Status headerError(std::string_view source, int line, std::string_view key, std::string_view what) {
  if (key.empty()) return absl::InvalidArgumentError(fmt::format("{}: line {}: {}", source, line, what));
  return absl::InvalidArgumentError(fmt::format("{}: line {}: key '{}': {}", source, line, key, what));
}

StatusOr<std::vector<double>> parseList(std::string_view source, const std::string& key, const Entry& e) {
  std::vector<double> out;
  std::string_view v = e.value;
  size_t start = 0;
  while (start <= v.size()) {
    size_t comma = v.find(',', start);
    std::string_view tok =
        trim(v.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    double d = 0.0;
    if (tok.empty() && comma == std::string_view::npos && !out.empty()) break;  // trailing comma
    if (!parseDouble(tok, &d) || !std::isfinite(d)) {
      return headerError(
          source, e.line, key,
          fmt::format("value {} is '{}', expected a number", out.size() + 1, std::string(tok)));
    }
    out.push_back(d);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

size_t bytesPerSample(int data_type) {
  switch (data_type) {
    case 1:
      return 1;
    case 2:
      return 2;
    case 3:
      return 4;
    case 4:
      return 4;
    case 5:
      return 8;
    case 12:
      return 2;
    default:
      return 0;
  }
}

double unitToNm(const std::string& units) {
  const std::string u = normaliseKey(units);
  if (u == "nanometers" || u == "nanometer" || u == "nanometres" || u == "nm") return 1.0;
  if (u == "micrometers" || u == "micrometer" || u == "micrometres" || u == "microns" || u == "micron" ||
      u == "um" || u == "\xc2\xb5m")
    return 1000.0;
  if (u == "millimeters" || u == "millimeter" || u == "mm") return 1e6;
  if (u == "wavenumber" || u == "cm-1" || u == "1/cm") return -1.0;
  return 0.0;
}

}  // namespace mvhsi::spectral::envi
