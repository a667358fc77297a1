// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/capture_query.h"

#include "core/base/atomic_file.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;

StatusOr<Manifest> readCaptureManifest(const CaptureStore& store, const std::string& id, std::string* text) {
  if (!isValidCaptureId(id))
    return absl::InvalidArgumentError(fmt::format("'{}' is not a capture id (YYYYMMDDTHHMMSSZ-xxxxxx)", id));
  auto json = readFile(store.captureDir(id) / "manifest.json");
  if (!json.ok()) {
    if (json.status().code() == absl::StatusCode::kNotFound)
      return absl::NotFoundError(fmt::format("no capture {} (mvhsictl list shows the captures)", id));
    return json.status();
  }
  auto m = capture::parseManifest(*json, capture::kManifestFile, absl::StatusCode::kDataLoss);
  if (m.ok() && text) *text = std::move(*json);
  return m;
}

StatusOr<CaptureDetails> CaptureQuery::details(const std::string& id) const {
  CaptureDetails c;
  MVHSI_ASSIGN_OR_RETURN(Manifest m, readCaptureManifest(store_, id, &c.manifest_json));
  c.summary = CatalogueEntry::fromManifest(m);
  if (auto row = catalogue_.get(id); row.ok() && row->has_value()) {
    c.summary.processing_state = (*row)->processing_state;
    c.summary.processing_error = (*row)->processing_error;
  }
  c.files = std::move(m.files);
  c.recovered_files = std::move(m.recovered_files);
  c.processed_files = processedFiles(id);
  c.directory = store_.captureDir(id);
  return c;
}

// Results of processing (processed/) are not in the manifest: their sizes and checksums are the ones recorded
// when processing completed (processed/files.json).
std::vector<FileEntry> CaptureQuery::processedFiles(const std::string& id) const {
  std::vector<FileEntry> files = store_.processedFiles(id);
  for (FileEntry& f : files) f.role = "processed";
  return files;
}

StatusOr<std::vector<CatalogueEntry>> CaptureQuery::list(const CatalogueQuery& query) const {
  return catalogue_.list(query);
}

StatusOr<DownloadableFile> CaptureQuery::file(const std::string& id, const std::string& path) const {
  MVHSI_ASSIGN_OR_RETURN(CaptureDetails c, details(id));
  for (const auto* list : {&c.files, &c.recovered_files, &c.processed_files})
    for (const FileEntry& f : *list)
      if (f.path == path) return DownloadableFile{c.directory / f.path, f.sha256};
  return absl::NotFoundError(
      fmt::format("capture {} has no file '{}' (mvhsictl show {} lists them)", id, path, id));
}

}  // namespace mvhsi::daemon
