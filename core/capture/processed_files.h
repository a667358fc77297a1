// SPDX-License-Identifier: Apache-2.0
// processed/files.json (schema mvhsi.processed-files/1, docs/schema/mvhsi.processed-files-1.schema.json):
// every file of a capture's processed/ directory with its size and SHA-256, written by the daemon when a
// processing run completes. Sizes and checksums come from where the file was written: the pipeline's
// results.json for its outputs, the daemon itself for results.json, its log and anything else the command
// left. The daemon lists and serves processed files from it, without hashing them again.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "core/capture/manifest.h"

namespace mvhsi::capture {

inline constexpr const char* kProcessedFilesSchema = "mvhsi.processed-files/1";
inline constexpr const char* kProcessedFilesFile = "files.json";

struct ProcessedFiles {
  std::string schema = kProcessedFilesSchema;
  std::vector<FileEntry> files;  // paths relative to the processed directory; files.json itself is not listed

  nlohmann::json toJson() const;
  std::string dump() const;  // pretty JSON + newline
};

// Messages start with `source`; InvalidArgument for text that is not such a file.
StatusOr<ProcessedFiles> parseProcessedFiles(std::string_view text,
                                             std::string_view source = kProcessedFilesFile);
// <dir>/files.json; NotFound when it is missing.
StatusOr<ProcessedFiles> readProcessedFiles(const std::filesystem::path& dir);

// The index of the processed directory `dir` as its files were written: the files its results.json (schema
// mvhsi.results/1) lists, with the size and SHA-256 recorded there when the file is there with that size;
// every other regular file (results.json itself, the log, whatever a processing command left) hashed now.
// Sorted by path.
StatusOr<ProcessedFiles> indexProcessedFiles(const std::filesystem::path& dir);

}  // namespace mvhsi::capture
