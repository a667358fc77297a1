// SPDX-License-Identifier: Apache-2.0
// parseEnviHeader: the header's lines into keys, then the layout, the bands and the scaling they give.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "core/spectral/envi.h"
#include "core/spectral/envi_text.h"

namespace mvhsi::spectral {
namespace {

using namespace envi;

using Entries = std::map<std::string, Entry>;

// The header's `key = value` lines (keys normalised; braced values may span lines), after the ENVI magic.
StatusOr<Entries> readEntries(std::string_view text, std::string_view source) {
  Entries entries;
  int line_no = 0;
  bool magic = false;
  // Accumulating a braced value across lines:
  std::string open_key;
  int open_line = 0;
  std::string open_value;

  size_t pos = 0;
  while (pos <= text.size()) {
    size_t eol = text.find('\n', pos);
    std::string_view line =
        text.substr(pos, eol == std::string_view::npos ? std::string_view::npos : eol - pos);
    pos = eol == std::string_view::npos ? text.size() + 1 : eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);

    if (!open_key.empty()) {
      const size_t close = line.find('}');
      if (close == std::string_view::npos) {
        open_value += ' ';
        open_value += line;
        continue;
      }
      open_value += ' ';
      open_value += line.substr(0, close);
      if (!trim(line.substr(close + 1)).empty()) {
        return headerError(source, line_no, open_key, "unexpected text after the closing '}'");
      }
      entries[open_key] = {std::string(trim(open_value)), open_line};
      open_key.clear();
      continue;
    }

    const std::string_view t = trim(line);
    if (t.empty() || t.front() == ';') continue;
    if (!magic) {
      if (lower(t) != "envi") {
        return absl::InvalidArgumentError(
            fmt::format("{}: line {}: not an ENVI header (the first line must be 'ENVI', got '{}')", source,
                        line_no, std::string(t.substr(0, 40))));
      }
      magic = true;
      continue;
    }
    const size_t eq = t.find('=');
    if (eq == std::string_view::npos) {
      return headerError(source, line_no, "",
                         fmt::format("expected 'key = value', got '{}'", std::string(t.substr(0, 60))));
    }
    const std::string key = normaliseKey(t.substr(0, eq));
    if (key.empty()) return headerError(source, line_no, "", "empty key before '='");
    std::string_view value = trim(t.substr(eq + 1));
    if (!value.empty() && value.front() == '{') {
      value.remove_prefix(1);
      const size_t close = value.find('}');
      if (close == std::string_view::npos) {
        open_key = key;
        open_line = line_no;
        open_value = std::string(value);
        continue;
      }
      if (!trim(value.substr(close + 1)).empty()) {
        return headerError(source, line_no, key, "unexpected text after the closing '}'");
      }
      value = trim(value.substr(0, close));
    }
    entries[key] = {std::string(value), line_no};
  }
  if (!open_key.empty()) {
    return headerError(source, open_line, open_key,
                       "'{' is never closed by '}' before the end of the header");
  }
  if (!magic) return absl::InvalidArgumentError(fmt::format("{}: empty file, not an ENVI header", source));

  return entries;
}

// samples, lines, bands, data type, header offset, interleave, byte order.
Status readLayout(const Entries& entries, std::string_view source, EnviHeader& h) {
  auto requireInt = [&](const std::string& key, long long min_value, long long* out) -> Status {
    auto it = entries.find(key);
    if (it == entries.end()) {
      return absl::InvalidArgumentError(fmt::format("{}: required key '{}' is missing", source, key));
    }
    if (!parseInt(it->second.value, out) || *out < min_value) {
      return headerError(source, it->second.line, key,
                         fmt::format("expected an integer ≥ {}, got '{}'", min_value, it->second.value));
    }
    return OkStatus();
  };
  long long samples = 0, lines = 0, bands = 0, v = 0;
  MVHSI_RETURN_IF_ERROR(requireInt("samples", 1, &samples));
  MVHSI_RETURN_IF_ERROR(requireInt("lines", 1, &lines));
  MVHSI_RETURN_IF_ERROR(requireInt("bands", 1, &bands));
  // The product in double: three values of up to 2^63 would overflow any integer type (found by fuzzing,
  // tests/fuzz/corpus/envi_header/regress-*); the header's own numbers are named, not clamped ones.
  constexpr double kMaxSamples = static_cast<double>(1LL << 34);
  if (static_cast<double>(samples) * static_cast<double>(lines) * static_cast<double>(bands) > kMaxSamples) {
    return absl::InvalidArgumentError(fmt::format("{}: {}×{}×{} samples is beyond what this reader handles",
                                                  source, samples, lines, bands));
  }
  for (const auto& [key, value] : {std::pair{"samples", samples}, {"lines", lines}, {"bands", bands}})
    if (value > std::numeric_limits<int>::max())
      return headerError(source, entries.at(key).line, key,
                         fmt::format("{} is beyond what this reader handles (at most {})", value,
                                     std::numeric_limits<int>::max()));
  h.samples = static_cast<int>(samples);
  h.lines = static_cast<int>(lines);
  h.bands = static_cast<int>(bands);
  MVHSI_RETURN_IF_ERROR(requireInt("data type", 1, &v));
  h.data_type = static_cast<int>(v);
  if (bytesPerSample(h.data_type) == 0) {
    return headerError(
        source, entries.at("data type").line, "data type",
        fmt::format("data type {} is not supported (use 1, 2, 3, 4, 5 or 12; complex and 64-bit "
                    "integer types are not)",
                    h.data_type));
  }
  if (auto it = entries.find("header offset"); it != entries.end()) {
    if (!parseInt(it->second.value, &h.header_offset) || h.header_offset < 0) {
      return headerError(source, it->second.line, "header offset",
                         fmt::format("expected an integer ≥ 0, got '{}'", it->second.value));
    }
  }
  if (auto it = entries.find("interleave"); it != entries.end()) {
    const std::string il = lower(trim(it->second.value));
    if (il == "bsq")
      h.interleave = EnviInterleave::Bsq;
    else if (il == "bil")
      h.interleave = EnviInterleave::Bil;
    else if (il == "bip")
      h.interleave = EnviInterleave::Bip;
    else {
      return headerError(source, it->second.line, "interleave",
                         fmt::format("expected bsq, bil or bip, got '{}'", it->second.value));
    }
  } else if (h.bands > 1) {
    h.notes.push_back("no 'interleave' key: assumed bsq");
  }
  if (auto it = entries.find("byte order"); it != entries.end()) {
    if (!parseInt(it->second.value, &v) || (v != 0 && v != 1)) {
      return headerError(
          source, it->second.line, "byte order",
          fmt::format("expected 0 (little endian) or 1 (big endian), got '{}'", it->second.value));
    }
    h.byte_order = static_cast<int>(v);
  } else if (bytesPerSample(h.data_type) > 1) {
    h.notes.push_back("no 'byte order' key: assumed 0 (little endian)");
  }
  return OkStatus();
}

// wavelength units, wavelength and fwhm, converted to nm.
Status readBands(const Entries& entries, std::string_view source, EnviHeader& h) {
  double unit = 1.0;
  bool have_units = false;
  if (auto it = entries.find("wavelength units"); it != entries.end()) {
    unit = unitToNm(it->second.value);
    have_units = unit != 0.0;
    if (!have_units) {
      h.notes.push_back(fmt::format("'wavelength units = {}' is not a length; units guessed from the values",
                                    it->second.value));
    }
  }
  if (auto it = entries.find("wavelength"); it != entries.end()) {
    MVHSI_ASSIGN_OR_RETURN(std::vector<double> wl, parseList(source, "wavelength", it->second));
    if (static_cast<int>(wl.size()) != h.bands) {
      return headerError(source, it->second.line, "wavelength",
                         fmt::format("has {} values but bands = {}", wl.size(), h.bands));
    }
    if (!have_units) {
      // ENVI files from many instruments omit the units: values below 30 can only be micrometres.
      const double mx = *std::max_element(wl.begin(), wl.end());
      unit = mx < 30.0 ? 1000.0 : 1.0;
      h.notes.push_back(fmt::format("no usable 'wavelength units': values up to {} taken as {}", mx,
                                    unit == 1.0 ? "nanometres" : "micrometres"));
    }
    for (double& w : wl) w = unit > 0.0 ? w * unit : (w > 0.0 ? 1e7 / w : 0.0);
    for (size_t b = 0; b < wl.size(); ++b) {
      if (!(wl[b] > 0.0)) {
        return headerError(source, it->second.line, "wavelength",
                           fmt::format("value {} is not a positive wavelength", b + 1));
      }
    }
    h.wavelength_nm = wl;
    if (auto f = entries.find("fwhm"); f != entries.end()) {
      MVHSI_ASSIGN_OR_RETURN(std::vector<double> fw, parseList(source, "fwhm", f->second));
      if (static_cast<int>(fw.size()) != h.bands) {
        return headerError(source, f->second.line, "fwhm",
                           fmt::format("has {} values but bands = {}", fw.size(), h.bands));
      }
      for (size_t b = 0; b < fw.size(); ++b) {
        if (!(fw[b] >= 0.0)) {
          return headerError(source, f->second.line, "fwhm", fmt::format("value {} is negative", b + 1));
        }
        // For wavenumbers: |dλ| = λ²/1e7 · dν.
        fw[b] = unit > 0.0 ? fw[b] * unit : wl[b] * wl[b] / 1e7 * fw[b];
      }
      h.fwhm_nm = fw;
    }
  } else if (entries.count("fwhm")) {
    h.notes.push_back("'fwhm' without 'wavelength' ignored");
  }
  return OkStatus();
}

// reflectance scale factor and data ignore value.
Status readScaling(const Entries& entries, std::string_view source, EnviHeader& h) {
  if (auto it = entries.find("reflectance scale factor"); it != entries.end()) {
    double s = 0.0;
    if (!parseDouble(it->second.value, &s) || !(s > 0.0) || !std::isfinite(s)) {
      return headerError(source, it->second.line, "reflectance scale factor",
                         fmt::format("expected a positive number, got '{}'", it->second.value));
    }
    h.reflectance_scale_factor = s;
  }
  if (auto it = entries.find("data ignore value"); it != entries.end()) {
    double s = 0.0;
    if (!parseDouble(it->second.value, &s)) {
      return headerError(source, it->second.line, "data ignore value",
                         fmt::format("expected a number, got '{}'", it->second.value));
    }
    h.data_ignore_value = s;
  }
  return OkStatus();
}

}  // namespace

StatusOr<EnviHeader> parseEnviHeader(std::string_view text, std::string_view source) {
  MVHSI_ASSIGN_OR_RETURN(const Entries entries, readEntries(text, source));
  EnviHeader h;
  for (const auto& [k, e] : entries) h.fields[k] = e.value;
  MVHSI_RETURN_IF_ERROR(readLayout(entries, source, h));
  if (auto it = entries.find("description"); it != entries.end()) h.description = it->second.value;
  MVHSI_RETURN_IF_ERROR(readBands(entries, source, h));
  MVHSI_RETURN_IF_ERROR(readScaling(entries, source, h));
  return h;
}

}  // namespace mvhsi::spectral
