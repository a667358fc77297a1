// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the fuzz targets (docs/security.md, "Fuzzed parsers"). Readers that only take a path get
// the input through a scratch file: one directory per process, because libFuzzer calls the target millions
// of times and creating a directory per call would dominate the run.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace mvhsi::fuzz {

inline std::string_view asText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// The process's scratch directory (created on first use, removed at exit).
const std::filesystem::path& scratchDir();

// The files of a corpus directory (recursively) or the file itself, sorted: a stable order makes a failure's
// log reproducible.
std::vector<std::filesystem::path> corpusFiles(const std::filesystem::path& corpus);

// Writes `bytes` to <scratchDir()>/<name> (truncating) and returns the path.
std::filesystem::path writeScratch(const std::string& name, std::string_view bytes);

}  // namespace mvhsi::fuzz

// Every target defines this (libFuzzer's entry point); the replay driver calls it for each corpus file.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
