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

// A capture the daemon died during: state → incomplete, every listed file verified (missing or changed →
// corrupt, named in the error), complete frames the manifest did not list yet → recovered_files.
void recoverInterrupted(Manifest& m, const fs::path& dir, const std::string& now_utc,
                        ReconcileReport& report) {
  report.interrupted.push_back(m.capture_id);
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
  for (const auto& p : problems) report.corrupt_files.push_back(m.capture_id + "/" + p);
  // Frames finished after the last manifest rewrite: complete (atomic rename) but unlisted.
  std::set<std::string> listed;
  for (const auto& f : m.files) listed.insert(f.path);
  for (const auto& f : m.recovered_files) listed.insert(f.path);
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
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
  std::string damaged;
  for (const auto& p : problems) damaged += (damaged.empty() ? "" : ", ") + p;
  m.error = fmt::format(
      "interrupted: the daemon stopped during the capture (crash, power loss or kill) after {} of {} steps; "
      "{} finished file(s) kept and verified{}{}",
      m.steps_done, m.steps_total, intact, problems.empty() ? "" : "; damaged: ", damaged);
  if (m.finished_at.empty()) m.finished_at = now_utc;
}

// The capture's catalogue row from its manifest, keeping the processing history; processing that was
// queued or running when the daemon stopped is interrupted.
Status updateRow(Catalogue& catalogue, const Manifest& m, const std::string& now_utc) {
  CatalogueEntry row = CatalogueEntry::fromManifest(m);
  MVHSI_ASSIGN_OR_RETURN(auto old, catalogue.get(m.capture_id));
  if (!old) return catalogue.upsert(row);
  row.processing_state = old->processing_state;
  row.processing_error = old->processing_error;
  row.processing_finished_at = old->processing_finished_at;
  row.processing_code = old->processing_code;
  if (row.processing_state == ProcessingState::Running || row.processing_state == ProcessingState::Queued) {
    row.processing_code.reset();
    row.processing_state = ProcessingState::Interrupted;
    row.processing_error = "the daemon stopped before processing finished; reprocess the capture";
    row.processing_finished_at = now_utc;
  }
  return catalogue.upsert(row, true);
}

// One capture directory; false when its manifest is unreadable (kept untouched, listed incomplete).
StatusOr<bool> reconcileCapture(CaptureStore& store, Catalogue& catalogue, const std::string& id,
                                const std::string& now_utc, ReconcileReport& report) {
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
      return false;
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
    recoverInterrupted(m, store.captureDir(id), now_utc, report);
  }
  if (rewrite) MVHSI_RETURN_IF_ERROR(store.writeManifest(m));
  MVHSI_RETURN_IF_ERROR(updateRow(catalogue, m, now_utc));
  return true;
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
    MVHSI_ASSIGN_OR_RETURN(bool readable, reconcileCapture(store, catalogue, id, now_utc, report));
    if (!readable) continue;
    // A processed/ an older daemon wrote has no record of its files yet: make it, once.
    MVHSI_ASSIGN_OR_RETURN(bool indexed, store.indexProcessed(id));
    report.processed_indexed += indexed;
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
