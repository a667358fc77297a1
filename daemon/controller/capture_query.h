// SPDX-License-Identifier: Apache-2.0
// Captures as clients see them: one capture with every file it lists (raw, recovered, processed), the
// catalogue's list, and the file a download may read. Read-only; the capture directories and the catalogue
// are written by the sequencer, the processing runner and reconciliation.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "daemon/storage/capture_store.h"
#include "daemon/storage/catalogue.h"

namespace mvhsi::daemon {

struct CaptureDetails {
  CatalogueEntry summary;  // from the manifest, with the catalogue's processing columns
  std::vector<FileEntry> files;
  std::vector<FileEntry> recovered_files;  // found complete after a crash
  std::vector<FileEntry> processed_files;  // under processed/, role "processed"
  std::string manifest_json;               // as stored
  std::filesystem::path directory;
};

// A file a client may download: one the capture lists, never a path of the client's choosing.
struct DownloadableFile {
  std::filesystem::path path;  // absolute
  std::string sha256;
};

// The manifest of capture `id`: InvalidArgument for a malformed id, NotFound (saying how to list the
// captures) when there is no such capture. `text` receives the stored JSON when not null.
StatusOr<Manifest> readCaptureManifest(const CaptureStore& store, const std::string& id,
                                       std::string* text = nullptr);

class CaptureQuery {
 public:
  CaptureQuery(const CaptureStore& store, Catalogue& catalogue) : store_(store), catalogue_(catalogue) {}

  StatusOr<CaptureDetails> details(const std::string& id) const;
  StatusOr<std::vector<CatalogueEntry>> list(const CatalogueQuery& query) const;
  // NotFound (naming the command that lists the files) unless `path` is one of the capture's files.
  StatusOr<DownloadableFile> file(const std::string& id, const std::string& path) const;

 private:
  std::vector<FileEntry> processedFiles(const std::string& id) const;
  // The summary's text fields within the request limits: one capture stored by an older version with a
  // huge or malformed field must not make the list fail for everyone.
  static void clip(CatalogueEntry& e);

  const CaptureStore& store_;
  Catalogue& catalogue_;
};

}  // namespace mvhsi::daemon
