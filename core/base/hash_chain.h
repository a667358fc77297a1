// SPDX-License-Identifier: Apache-2.0
// A hash-chained text log. Line i is `record_i TAB h_i` with h_i = SHA-256(h_{i-1} LF record_i) in hex and
// h_0 = kChainGenesis: editing a line breaks its own hash, removing or moving one breaks the next line's.
// A record is one line of text without tabs (compact JSON qualifies). Cutting lines off the end keeps the
// chain intact; compare the last hash with an earlier copy of it (the head) to catch that.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi {

inline constexpr std::string_view kChainGenesis =
    "0000000000000000000000000000000000000000000000000000000000000000";

// h_i from h_{i-1} and record_i.
std::string chainHash(std::string_view prev, std::string_view record);

// `record TAB hash LF`; InvalidArgument if the record holds a tab, a newline or a carriage return.
StatusOr<std::string> chainLine(std::string_view prev, std::string_view record);

struct ChainBreak {
  size_t line = 0;  // 1-based
  std::string what;
};

struct ChainReport {
  size_t lines = 0;
  std::string head;  // the hash of the last line (kChainGenesis for an empty log)
  std::vector<ChainBreak> breaks;
  std::vector<std::string> records;  // in file order, without their hashes
  bool intact() const { return breaks.empty(); }
};

// Checks every line. After a broken line the check goes on from that line's stored hash, so one edited line
// is one break, a removed line breaks the line after the gap, and two swapped lines break both
// and the line after them.
ChainReport verifyChain(std::string_view text);
// The same for a file; NotFound / PermissionDenied name the file.
StatusOr<ChainReport> verifyChainFile(const std::filesystem::path& path);

}  // namespace mvhsi
