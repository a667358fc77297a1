// SPDX-License-Identifier: Apache-2.0
#include "core/base/hash_chain.h"

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"

namespace mvhsi {

namespace {

bool isHexHash(std::string_view s) {
  if (s.size() != kChainGenesis.size()) return false;
  for (char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

}  // namespace

std::string chainHash(std::string_view prev, std::string_view record) {
  Sha256 h;
  h.update(prev);
  h.update("\n");
  h.update(record);
  return h.hexDigest();
}

StatusOr<std::string> chainLine(std::string_view prev, std::string_view record) {
  if (record.find_first_of("\t\n\r") != std::string_view::npos)
    return absl::InvalidArgumentError("a hash-chained record must not contain tabs or line breaks");
  return fmt::format("{}\t{}\n", record, chainHash(prev, record));
}

ChainReport verifyChain(std::string_view text) {
  ChainReport report;
  std::string prev(kChainGenesis);
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t end = text.find('\n', pos);
    const bool complete = end != std::string_view::npos;
    const std::string_view line = text.substr(pos, complete ? end - pos : std::string_view::npos);
    pos = complete ? end + 1 : text.size();
    const size_t n = ++report.lines;
    const size_t tab = line.rfind('\t');
    if (!complete) {
      report.breaks.push_back({n, "the last line is not complete (a write was cut short)"});
    }
    if (tab == std::string_view::npos || !isHexHash(line.substr(tab + 1))) {
      if (complete) report.breaks.push_back({n, "no hash at the end of the line"});
      report.records.emplace_back(line);
      continue;
    }
    const std::string_view record = line.substr(0, tab), stored = line.substr(tab + 1);
    report.records.emplace_back(record);
    if (complete && chainHash(prev, record) != stored)
      report.breaks.push_back(
          {n, "the hash does not match: this line was edited, or a line before it was removed or moved"});
    prev = std::string(stored);
  }
  report.head = prev;
  return report;
}

StatusOr<ChainReport> verifyChainFile(const std::filesystem::path& path) {
  MVHSI_ASSIGN_OR_RETURN(const std::string text, readFile(path));
  return verifyChain(text);
}

}  // namespace mvhsi
