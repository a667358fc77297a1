// SPDX-License-Identifier: Apache-2.0
#include "tests/fuzz/mutator.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <string_view>

namespace mvhsi::fuzz {
namespace {

constexpr std::array<char, 16> kInterestingBytes = {'\0', '\x7f', '\x80', '\xff', '\n', '\r', '"', '\'',
                                                    '{',  '}',    '[',    ']',    ':',  ',',  '-', '\\'};
constexpr std::array<std::string_view, 12> kInterestingNumbers = {
    "-1",    "0",      "2.5", "-0",     "4294967296",           "2147483648",
    "1e308", "-1e308", "nan", "1e-320", "99999999999999999999", "18446744073709551615"};

}  // namespace

std::string Mutator::mutate(const std::string& base, const std::string& other) {
  std::string s = base;
  const size_t moves = 1 + below(4);
  for (size_t i = 0; i < moves; ++i) move(s, other);
  if (s.size() > kMaxSize) s.resize(kMaxSize);
  return s;
}

void Mutator::move(std::string& s, const std::string& other) {
  switch (below(8)) {
    case 0:  // a bit flip
      if (!s.empty()) s[below(s.size())] ^= static_cast<char>(1u << below(8));
      break;
    case 1:  // an interesting byte
      if (!s.empty()) s[below(s.size())] = kInterestingBytes[below(kInterestingBytes.size())];
      break;
    case 2: {  // a range erased
      if (s.empty()) break;
      const size_t at = below(s.size());
      s.erase(at, 1 + below(std::min<size_t>(16, s.size() - at)));
      break;
    }
    case 3: {  // random bytes inserted
      std::string bytes(1 + below(8), '\0');
      for (char& c : bytes) c = static_cast<char>(below(256));
      s.insert(below(s.size() + 1), bytes);
      break;
    }
    case 4: {  // a range duplicated elsewhere
      if (s.empty()) break;
      const size_t from = below(s.size());
      const std::string chunk = s.substr(from, 1 + below(std::min<size_t>(64, s.size() - from)));
      s.insert(below(s.size() + 1), chunk);
      break;
    }
    case 5:  // a splice: this input's head, the other's tail
      s = s.substr(0, below(s.size() + 1)) + other.substr(below(other.size() + 1));
      break;
    case 6:  // truncated
      s.resize(below(s.size() + 1));
      break;
    default:
      replaceNumber(s);
      break;
  }
}

void Mutator::replaceNumber(std::string& s) {
  // The first run of digits at or after a random place; none → an extreme number inserted there.
  size_t at = below(s.size() + 1);
  while (at < s.size() && !std::isdigit(static_cast<unsigned char>(s[at]))) ++at;
  size_t end = at;
  while (end < s.size() && (std::isdigit(static_cast<unsigned char>(s[end])) || s[end] == '.')) ++end;
  s.replace(at, end - at, kInterestingNumbers[below(kInterestingNumbers.size())]);
}

}  // namespace mvhsi::fuzz
