// SPDX-License-Identifier: Apache-2.0
#include "tests/fuzz/fuzz_support.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <system_error>

namespace mvhsi::fuzz {
namespace {

// Owns the scratch directory; a function-local static because the fuzz entry point has no other place to
// keep state between calls.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "mvhsi-fuzz-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) {
      std::perror("mvhsi fuzz: mkdtemp");
      std::abort();  // the harness, not the parser: without a scratch directory nothing can be tested
    }
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace

const std::filesystem::path& scratchDir() {
  static const ScratchDir dir;
  return dir.path();
}

std::vector<std::filesystem::path> corpusFiles(const std::filesystem::path& corpus) {
  std::vector<std::filesystem::path> files;
  if (std::filesystem::is_directory(corpus)) {
    for (const auto& e : std::filesystem::recursive_directory_iterator(corpus))
      if (e.is_regular_file()) files.push_back(e.path());
  } else {
    files.push_back(corpus);
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::filesystem::path writeScratch(const std::string& name, std::string_view bytes) {
  std::filesystem::path p = scratchDir() / name;
  // A new file rather than a truncated one: ext4 (auto_da_alloc) flushes a file truncated to zero when it
  // is closed, which made every call wait for the disk (400 instead of 5000+ executions a second).
  std::error_code ec;
  std::filesystem::remove(p, ec);
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::perror("mvhsi fuzz: writing the scratch file");
    std::abort();
  }
  return p;
}

}  // namespace mvhsi::fuzz
