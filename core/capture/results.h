// SPDX-License-Identifier: Apache-2.0
// results.json of a processed capture (schema mvhsi.results/1, docs/schema/mvhsi.results-1.schema.json),
// written by the processing pipeline (`mvhsi fuse`, core/pipeline) into <capture>/processed/: which parts
// ran, their summaries, and every file written with its size and SHA-256, computed once when written.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"
#include "core/capture/manifest.h"

namespace mvhsi::capture {

inline constexpr const char* kResultsSchema = "mvhsi.results/1";
inline constexpr const char* kResultsFile = "results.json";

struct Results {
  std::string schema = kResultsSchema;
  struct {
    std::string name = "mvhsi", version, git;
  } software;
  std::string capture_id;
  std::string created_at;
  // Each part's summary as the module that ran it writes it (docs/oximetry.md, docs/reconstruction.md), or
  // {"error": why} / {"skipped": why}.
  nlohmann::json oximetry = nlohmann::json::object();
  nlohmann::json reconstruction = nlohmann::json::object();
  std::optional<nlohmann::json> registration;  // only when a surface was reconstructed
  nlohmann::json fusion = nlohmann::json::object();
  std::optional<nlohmann::json> regions;  // only when regions were given and could be read
  std::vector<FileEntry> files;           // every file written, paths relative to the results directory
  bool fused = false;                     // StO2 is on the surface
  bool complete = false;                  // every requested part was produced
  std::vector<std::string> warnings, notes;

  nlohmann::json toJson() const;
  std::string dump() const;  // pretty JSON + newline
};

// Messages start with `source`; InvalidArgument for text that is not a results file of this schema.
StatusOr<Results> resultsFromJson(const nlohmann::json& j, std::string_view source = kResultsFile);
StatusOr<Results> parseResults(std::string_view text, std::string_view source = kResultsFile);
// <dir>/results.json; NotFound when it is missing.
StatusOr<Results> readResults(const std::filesystem::path& dir);

}  // namespace mvhsi::capture
