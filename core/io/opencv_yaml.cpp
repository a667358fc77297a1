// SPDX-License-Identifier: Apache-2.0
#include "core/io/opencv_yaml.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>

namespace mvhsi::io {
namespace {

// Where the YAML proper starts: after OpenCV's "%YAML:1.0" directive line, which is not YAML 1.2 syntax.
size_t bodyStart(const std::string& text) {
  if (text.rfind("%YAML", 0) != 0) return 0;
  const size_t eol = text.find('\n');
  return eol == std::string::npos ? text.size() : eol + 1;
}

Status checkYamlStructure(const std::string& text, size_t start, std::string_view where) {
  const int line_offset = start > 0 ? 1 : 0;
  try {
    (void)YAML::Load(text.substr(start));  // not LoadAll: it never returns on ",sha" (yaml-cpp 0.7)
  } catch (const YAML::Exception& e) {
    return absl::DataLossError(fmt::format("{}:{}:{}: not valid YAML ({})", where,
                                           e.mark.line + 1 + line_offset, e.mark.column + 1, e.msg));
  }
  return OkStatus();
}

// OpenCV loops forever when a later line is indented less than the first key ("%YAML:1.0\n a: []\ns: -"),
// and yaml-cpp accepts that text. OpenCV writes its top-level map in column 0, so require it there: then no
// line can be indented less.
Status checkTopLevelInColumnZero(const std::string& text, size_t start, std::string_view where) {
  int line = start > 0 ? 2 : 1;
  for (size_t pos = start; pos < text.size(); ++line) {
    const size_t eol = std::min(text.find('\n', pos), text.size());
    const std::string_view row(text.data() + pos, eol - pos);
    const size_t first = row.find_first_not_of(" \t\r");
    if (first != std::string_view::npos && row[first] != '#' && row.substr(first, 3) != "---") {
      if (first == 0) return OkStatus();
      return absl::DataLossError(fmt::format(
          "{}:{}: the first key is indented; an OpenCV YAML file starts its top-level keys in column 1",
          where, line));
    }
    pos = eol + 1;
  }
  return OkStatus();
}

}  // namespace

Status checkOpenCvYamlText(const std::string& text, std::string_view where, std::string_view what) {
  // OpenCV's in-memory parser dereferences null on some texts with a NUL byte (a crash, not an exception).
  if (const size_t nul = text.find('\0'); nul != std::string::npos)
    return absl::DataLossError(
        fmt::format("{}: byte {} is NUL: not a text (YAML/XML) {} file", where, nul, what));
  // YAML only, never OpenCV's content sniffing: its XML parser dereferences null on damaged input
  // ("<?xml vern=" crashes it), and mvhsi and OpenCV's calibration samples write YAML.
  if (const size_t first = text.find_first_not_of(" \t\r\n");
      first != std::string::npos && text[first] == '<')
    return absl::InvalidArgumentError(fmt::format(
        "{}: an XML {} file; mvhsi reads the YAML form (OpenCV writes it for a .yml name)", where, what));
  const size_t start = bodyStart(text);
  MVHSI_RETURN_IF_ERROR(checkYamlStructure(text, start, where));
  return checkTopLevelInColumnZero(text, start, where);
}

}  // namespace mvhsi::io
