// SPDX-License-Identifier: Apache-2.0
#include "daemon/storage/reconcile.h"

#include <set>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;

namespace {

std::string roleOf(const std::string& rel) {
  if (rel.rfind("dslr/", 0) == 0) return rel.find("_raw") != std::string::npos ? "dslr_raw" : "dslr";
  if (rel.rfind("spectral/", 0) == 0) return "band";
  if (rel.rfind("reference/white", 0) == 0) return "white";
  if (rel.rfind("reference/dark", 0) == 0) return "dark";
  return "other";
}

// Removes temporaries under `dir`; returns how many.
int removeTemporaries(const fs::path& dir) {
  int n = 0;
  std::error_code ec;
  std::vector<fs::path> doomed;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file() && isAtomicWriteTemporary(it->path())) doomed.push_back(it->path());
  for (const auto& p : doomed) {
    fs::remove(p, ec);
    if (!ec) ++n;
  }
  return n;
}

}  // namespace

StatusOr<ReconcileReport> reconcile(CaptureStore& store, Catalogue& catalogue, const std::string& now_utc) {
  ReconcileReport report;
  std::error_code ec;
  // Unfinished deletions: the capture was already gone for clients; finish the job.
  for (const auto& e : fs::directory_iterator(store.capturesDir(), ec)) {
    if (e.path().filename().string().rfind(".deleting-", 0) == 0) fs::remove_all(e.path(), ec);
  }
  report.temporaries_removed += removeTemporaries(store.capturesDir());

  std::set<std::string> on_disk;
  for (const std::string& id : store.listCaptures()) {
    on_disk.insert(id);
    ++report.captures;
    const fs::path dir = store.captureDir(id);
    auto manifest = store.readManifest(id);
    Manifest m;
    bool rewrite = false;
    if (!manifest.ok()) {
      if (manifest.status().code() != absl::StatusCode::kNotFound) {
        // A manifest is written atomically, so an unreadable one means outside damage: keep it untouched
        // for inspection and show the capture as incomplete.
        report.unreadable.push_back(fmt::format("{}: {}", id, messageOf(manifest.status())));
        CatalogueEntry row;
        row.id = id;
        row.state = CaptureState::Incomplete;
        row.error = "manifest.json unreadable: " + messageOf(manifest.status());
        MVHSI_RETURN_IF_ERROR(catalogue.upsert(row));
        continue;
      }
      // Crash between creating the directory and the first manifest: nothing was recorded yet.
      m.capture_id = id;
      m.state = CaptureState::InProgress;
      rewrite = true;
    } else {
      m = *manifest;
    }
    if (m.state == CaptureState::InProgress) {
      rewrite = true;
      report.interrupted.push_back(id);
      m.state = CaptureState::Incomplete;
      std::vector<std::string> problems;
      int intact = 0;
      for (FileEntry& f : m.files) {
        auto sha = sha256File(dir / f.path);
        if (!sha.ok()) {
          f.corrupt = true;
          problems.push_back(f.path + " is missing");
        } else if (*sha != f.sha256) {
          f.corrupt = true;
          problems.push_back(f.path + " does not match its checksum");
        } else {
          ++intact;
        }
      }
      for (const auto& p : problems) report.corrupt_files.push_back(id + "/" + p);
      // Frames finished after the last manifest rewrite: complete (atomic rename) but unlisted.
      std::set<std::string> listed;
      for (const auto& f : m.files) listed.insert(f.path);
      for (const auto& f : m.recovered_files) listed.insert(f.path);
      for (auto it = fs::recursive_directory_iterator(dir, ec);
           !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (!it->is_regular_file()) continue;
        const std::string rel = fs::relative(it->path(), dir).string();
        if (rel == "manifest.json" || rel.rfind("processed", 0) == 0 || listed.count(rel)) continue;
        auto sha = sha256File(it->path());
        if (!sha.ok()) continue;
        FileEntry f;
        f.path = rel;
        f.sha256 = *sha;
        f.bytes = uint64_t(fs::file_size(it->path(), ec));
        f.role = roleOf(rel);
        m.recovered_files.push_back(f);
        ++report.recovered_files;
      }
      m.error = fmt::format(
          "interrupted: the daemon stopped during the capture (crash, power loss or kill) after {} of {} "
          "steps; "
          "{} finished file(s) kept and verified{}{}",
          m.steps_done, m.steps_total, intact, problems.empty() ? "" : "; damaged: ", [&] {
            std::string s;
            for (const auto& p : problems) s += (s.empty() ? "" : ", ") + p;
            return s;
          }());
      if (m.finished_at.empty()) m.finished_at = now_utc;
    }
    if (rewrite) MVHSI_RETURN_IF_ERROR(store.writeManifest(m));

    CatalogueEntry row = CatalogueEntry::fromManifest(m);
    MVHSI_ASSIGN_OR_RETURN(auto old, catalogue.get(id));
    bool keep_processing = false;
    if (old) {
      row.processing_state = old->processing_state;
      row.processing_error = old->processing_error;
      row.processing_finished_at = old->processing_finished_at;
      if (row.processing_state == ProcessingState::Running ||
          row.processing_state == ProcessingState::Queued) {
        row.processing_state = ProcessingState::Interrupted;
        row.processing_error = "the daemon stopped before processing finished; reprocess the capture";
        row.processing_finished_at = now_utc;
      }
      keep_processing = true;
    }
    MVHSI_RETURN_IF_ERROR(catalogue.upsert(row, keep_processing));
  }
  MVHSI_ASSIGN_OR_RETURN(auto ids, catalogue.ids());
  for (const auto& id : ids) {
    if (on_disk.count(id)) continue;
    MVHSI_RETURN_IF_ERROR(catalogue.remove(id));
    report.rows_removed.push_back(id);
  }
  return report;
}

}  // namespace mvhsi::daemon
