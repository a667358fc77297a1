// SPDX-License-Identifier: Apache-2.0
// SQLite index of the captures under a data root (<root>/catalogue.sqlite). The capture directories and their
// manifests are the truth; the catalogue is rebuilt from them by reconcile() at every start-up, so losing it
// loses nothing but processing history. WAL journal, synchronous=NORMAL (see catalogue.cpp).
#pragma once

#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/base/status.h"
#include "core/capture/manifest.h"

struct sqlite3;

namespace mvhsi::daemon {

struct CatalogueEntry {
  std::string id;
  capture::CaptureState state = capture::CaptureState::InProgress;  // the manifest's
  capture::CaptureKind kind = capture::CaptureKind::Subject;
  capture::SpectralMode mode = capture::SpectralMode::Lctf;
  std::string subject_id, session_id, notes;
  std::string started_at, finished_at, error;
  std::string references_from;
  std::string run_id, run_stage;  // the protocol run that took it, and its stage
  int files = 0;
  uint64_t bytes = 0;
  int steps_done = 0, steps_total = 0;
  capture::ProcessingState processing_state = capture::ProcessingState::None;
  std::string processing_error;
  std::string processing_finished_at;
  // Why a failed processing failed, as the code its stream ends with; none when not recorded.
  std::optional<absl::StatusCode> processing_code;

  static CatalogueEntry fromManifest(const capture::Manifest& m);
};

// Filters as clients give them (the rows' text: "complete", "reference"); an unknown value matches nothing.
struct CatalogueQuery {
  std::string subject_id{};  // "" = any
  std::string session_id{};  // "" = any
  std::string run_id{};      // "" = any
  std::string state{};       // "" = any
  std::string kind{};        // "" = any
  int limit = 0;             // 0 = no limit; newest first
};

class Catalogue {
 public:
  // Opens (creating if needed) the database; Internal/PermissionDenied naming the file otherwise.
  static StatusOr<std::unique_ptr<Catalogue>> open(const std::filesystem::path& path);
  ~Catalogue();
  Catalogue(const Catalogue&) = delete;
  Catalogue& operator=(const Catalogue&) = delete;

  // Inserts or replaces the row; processing columns are kept unless `with_processing`.
  Status upsert(const CatalogueEntry& entry, bool with_processing = false);
  StatusOr<std::optional<CatalogueEntry>> get(const std::string& id);
  StatusOr<std::vector<CatalogueEntry>> list(const CatalogueQuery& query = {});
  StatusOr<std::vector<std::string>> ids();
  Status remove(const std::string& id);
  // `code`: a failed processing's (none for the other states).
  Status setProcessing(const std::string& id, capture::ProcessingState state, const std::string& error,
                       const std::string& finished_at, std::optional<absl::StatusCode> code = std::nullopt);
  // Captures whose references_from is `id` (they need its white/dark frames).
  StatusOr<std::vector<std::string>> referencing(const std::string& id);

 private:
  Catalogue(sqlite3* db, std::filesystem::path path);
  Status exec(const char* sql);
  Status addMissingColumns();
  std::mutex mutex_;
  sqlite3* db_;
  std::filesystem::path path_;
};

}  // namespace mvhsi::daemon
