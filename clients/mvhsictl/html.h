// SPDX-License-Identifier: Apache-2.0
// Text into the report's HTML (element content and attribute values).
#pragma once

#include <string>

namespace mvhsi::ctl {

inline std::string htmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace mvhsi::ctl
