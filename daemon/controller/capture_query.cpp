// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/capture_query.h"

#include "core/base/atomic_file.h"
#include "daemon/controller/request_checks.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;

StatusOr<Manifest> readCaptureManifest(const CaptureStore& store, const std::string& id, std::string* text) {
  MVHSI_RETURN_IF_ERROR(checkCaptureId("id", id));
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
  clip(c.summary);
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
  MVHSI_ASSIGN_OR_RETURN(std::vector<CatalogueEntry> rows, catalogue_.list(query));
  for (CatalogueEntry& e : rows) clip(e);
  return rows;
}

void CaptureQuery::clip(CatalogueEntry& e) {
  constexpr TextLimit kMessage{1024, true};  // errors the daemon wrote (they quote abort reasons)
  e.subject_id = clipText(e.subject_id, kIdLimit);
  e.session_id = clipText(e.session_id, kIdLimit);
  e.notes = clipText(e.notes, kNotesLimit);
  e.error = clipText(e.error, kMessage);
  e.processing_error = clipText(e.processing_error, kMessage);
}

StatusOr<DownloadableFile> CaptureQuery::file(const std::string& id, const std::string& path) const {
  MVHSI_ASSIGN_OR_RETURN(CaptureDetails c, details(id));
  for (const auto* list : {&c.files, &c.recovered_files, &c.processed_files})
    for (const FileEntry& f : *list)
      if (f.path == path) return DownloadableFile{c.directory / f.path, f.sha256};
  return absl::NotFoundError(
      fmt::format("capture {} has no file {} (mvhsictl show {} lists them)", id, quoteForError(path), id));
}

}  // namespace mvhsi::daemon
