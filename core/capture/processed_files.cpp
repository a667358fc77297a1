// SPDX-License-Identifier: Apache-2.0
#include "core/capture/processed_files.h"

#include <algorithm>
#include <map>
#include <system_error>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/capture/json_fields.h"
#include "core/capture/results.h"

namespace mvhsi::capture {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// What a file the pipeline did not list is.
std::string roleOf(const std::string& rel) {
  if (rel == kResultsFile) return "results";
  if (rel == "processing.log") return "log";
  return "other";
}

}  // namespace

json ProcessedFiles::toJson() const {
  json j = {{"schema", schema}, {"files", json::array()}};
  for (const FileEntry& f : files) j["files"].push_back(capture::toJson(f));
  return j;
}

std::string ProcessedFiles::dump() const { return toJson().dump(2) + "\n"; }

StatusOr<ProcessedFiles> parseProcessedFiles(std::string_view text, std::string_view source) {
  MVHSI_ASSIGN_OR_RETURN(const json j, parseJsonText(text, source));
  if (!j.is_object()) return absl::InvalidArgumentError(fmt::format("{}: not a JSON object", source));
  const JsonFields top(j, source);
  ProcessedFiles p;
  MVHSI_RETURN_IF_ERROR(top.requireSchema(kProcessedFilesSchema, p.schema));
  MVHSI_ASSIGN_OR_RETURN(const json* files, top.array("files"));
  for (size_t i = 0; files && i < files->size(); ++i) {
    MVHSI_ASSIGN_OR_RETURN(FileEntry e,
                           parseFileEntry(JsonFields((*files)[i], source, fmt::format("files[{}]", i))));
    p.files.push_back(std::move(e));
  }
  return p;
}

StatusOr<ProcessedFiles> readProcessedFiles(const fs::path& dir) {
  const fs::path path = dir / kProcessedFilesFile;
  MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(path));
  return parseProcessedFiles(text, path.string());
}

StatusOr<ProcessedFiles> indexProcessedFiles(const fs::path& dir) {
  // A command other than `mvhsi fuse` may write no results.json, or another one: then everything is hashed.
  std::vector<FileEntry> recorded;
  if (auto results = readResults(dir); results.ok()) recorded = std::move(results->files);
  std::map<std::string, const FileEntry*> known;
  for (const FileEntry& f : recorded) known[f.path] = &f;
  std::vector<fs::path> paths;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (it->is_regular_file() && it->path() != dir / kProcessedFilesFile) paths.push_back(it->path());
  }
  if (ec) return absl::InternalError(fmt::format("{}: cannot list ({})", dir.string(), ec.message()));
  std::sort(paths.begin(), paths.end());
  ProcessedFiles index;
  for (const fs::path& p : paths) {
    const std::string rel = fs::relative(p, dir, ec).generic_string();
    const uint64_t bytes = fs::file_size(p, ec);
    auto k = known.find(rel);
    if (k != known.end() && !ec && k->second->bytes == bytes) {
      index.files.push_back(*k->second);
      continue;
    }
    FileEntry e;
    e.path = rel;
    e.bytes = ec ? 0 : bytes;
    MVHSI_ASSIGN_OR_RETURN(e.sha256, sha256File(p));
    e.role = roleOf(rel);
    index.files.push_back(std::move(e));
  }
  return index;
}

}  // namespace mvhsi::capture
