// SPDX-License-Identifier: Apache-2.0
#include "daemon/controller/capture_query.h"

#include <algorithm>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"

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
  auto m = Manifest::parse(*json);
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

// Results of processing (processed/) are not in the manifest: listed and checksummed here.
std::vector<FileEntry> CaptureQuery::processedFiles(const std::string& id) const {
  const fs::path dir = store_.captureDir(id);
  const fs::path processed = dir / "processed";
  std::vector<FileEntry> out;
  std::error_code ec;
  if (!fs::is_directory(processed, ec)) return out;
  std::vector<fs::path> files;
  for (auto it = fs::recursive_directory_iterator(processed, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    if (it->is_regular_file()) files.push_back(it->path());
  std::sort(files.begin(), files.end());
  for (const auto& p : files) {
    FileEntry f;
    f.path = fs::relative(p, dir).string();
    f.bytes = fs::file_size(p, ec);
    f.sha256 = sha256File(p).value_or("");
    f.role = "processed";
    out.push_back(std::move(f));
  }
  return out;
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
