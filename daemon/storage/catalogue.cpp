// SPDX-License-Identifier: Apache-2.0
#include "daemon/storage/catalogue.h"

#include <sqlite3.h>

#include <set>

#include "core/base/status_code_name.h"

namespace mvhsi::daemon {
namespace {

struct StmtDeleter {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Stmt = std::unique_ptr<sqlite3_stmt, StmtDeleter>;

constexpr const char* kColumns =
    "id, state, kind, mode, subject_id, session_id, notes, started_at, finished_at, error, references_from, "
    "files, "
    "bytes, steps_done, steps_total, processing_state, processing_error, processing_finished_at, run_id, "
    "run_stage, processing_code";

std::string text(sqlite3_stmt* s, int col) {
  const unsigned char* t = sqlite3_column_text(s, col);
  return t ? reinterpret_cast<const char*>(t) : "";
}

// A row's enumerations are written by upsert/setProcessing; anything else there was not written by us.
template <typename E, typename Parse>
Status column(sqlite3_stmt* s, int col, E& out, Parse parse, const std::filesystem::path& path,
              const std::string& id) {
  auto v = parse(text(s, col));
  if (!v.ok())
    return absl::DataLossError(
        fmt::format("catalogue {}: capture {}: {}", path.string(), id, messageOf(v.status())));
  out = *v;
  return OkStatus();
}

StatusOr<CatalogueEntry> readRow(sqlite3_stmt* s, const std::filesystem::path& path) {
  CatalogueEntry e;
  int c = 0;
  e.id = text(s, c++);
  MVHSI_RETURN_IF_ERROR(column(s, c++, e.state, capture::parseCaptureState, path, e.id));
  MVHSI_RETURN_IF_ERROR(column(s, c++, e.kind, capture::parseCaptureKind, path, e.id));
  MVHSI_RETURN_IF_ERROR(column(s, c++, e.mode, capture::parseSpectralMode, path, e.id));
  e.subject_id = text(s, c++);
  e.session_id = text(s, c++);
  e.notes = text(s, c++);
  e.started_at = text(s, c++);
  e.finished_at = text(s, c++);
  e.error = text(s, c++);
  e.references_from = text(s, c++);
  e.files = sqlite3_column_int(s, c++);
  e.bytes = uint64_t(sqlite3_column_int64(s, c++));
  e.steps_done = sqlite3_column_int(s, c++);
  e.steps_total = sqlite3_column_int(s, c++);
  MVHSI_RETURN_IF_ERROR(column(s, c++, e.processing_state, capture::parseProcessingState, path, e.id));
  e.processing_error = text(s, c++);
  e.processing_finished_at = text(s, c++);
  e.run_id = text(s, c++);
  e.run_stage = text(s, c++);
  e.processing_code = statusCodeFromName(text(s, c++));
  return e;
}

}  // namespace

CatalogueEntry CatalogueEntry::fromManifest(const capture::Manifest& m) {
  CatalogueEntry e;
  e.id = m.capture_id;
  e.state = m.state;
  e.kind = m.kind;
  e.mode = m.mode;
  e.subject_id = m.subject_id;
  e.session_id = m.session_id;
  e.notes = m.notes;
  e.started_at = m.started_at;
  e.finished_at = m.finished_at;
  e.error = m.error;
  e.references_from = m.references_from;
  e.run_id = m.run.id;
  e.run_stage = m.run.stage;
  e.files = int(m.files.size());
  for (const auto& f : m.files) e.bytes += f.bytes;
  e.steps_done = m.steps_done;
  e.steps_total = m.steps_total;
  return e;
}

Catalogue::Catalogue(sqlite3* db, std::filesystem::path path) : db_(db), path_(std::move(path)) {}

Catalogue::~Catalogue() { sqlite3_close(db_); }

Status Catalogue::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), msg));
  }
  return OkStatus();
}

StatusOr<std::unique_ptr<Catalogue>> Catalogue::open(const std::filesystem::path& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return absl::PermissionDeniedError(
        fmt::format("catalogue {}: cannot open ({}); check the data root's permissions", path.string(), msg));
  }
  std::unique_ptr<Catalogue> c(new Catalogue(db, path));
  sqlite3_busy_timeout(db, 5000);
  // WAL + synchronous=NORMAL: always consistent; a power loss may drop the last transactions, which
  // start-up reconciliation restores from the manifests (the truth), so commits need no fsync.
  MVHSI_RETURN_IF_ERROR(c->exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;"));
  MVHSI_RETURN_IF_ERROR(c->exec(
      "CREATE TABLE IF NOT EXISTS captures ("
      " id TEXT PRIMARY KEY, state TEXT NOT NULL, kind TEXT, mode TEXT, subject_id TEXT, session_id TEXT,"
      " notes TEXT, started_at TEXT, finished_at TEXT, error TEXT, references_from TEXT, files INTEGER,"
      " bytes INTEGER, steps_done INTEGER, steps_total INTEGER, processing_state TEXT DEFAULT '',"
      " processing_error TEXT DEFAULT '', processing_finished_at TEXT DEFAULT '');"
      "CREATE INDEX IF NOT EXISTS captures_subject ON captures(subject_id);"
      "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);"
      "INSERT OR IGNORE INTO meta VALUES ('schema', 'mvhsi.catalogue/1');"));
  MVHSI_RETURN_IF_ERROR(c->addMissingColumns());
  return c;
}

// Catalogues written by earlier versions lack later columns: they are added (empty). Reconciliation fills
// the run columns from the manifests at the same start-up; an old failed processing keeps no code (its
// stream then ends INTERNAL, as it did).
Status Catalogue::addMissingColumns() {
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT name FROM pragma_table_info('captures')", -1, &raw, nullptr) !=
      SQLITE_OK)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  Stmt s(raw);
  std::set<std::string> columns;
  while (sqlite3_step(s.get()) == SQLITE_ROW) columns.insert(text(s.get(), 0));
  if (!columns.count("run_id"))
    MVHSI_RETURN_IF_ERROR(
        exec("ALTER TABLE captures ADD COLUMN run_id TEXT DEFAULT '';"
             "ALTER TABLE captures ADD COLUMN run_stage TEXT DEFAULT '';"
             "CREATE INDEX IF NOT EXISTS captures_run ON captures(run_id);"));
  if (!columns.count("processing_code"))
    MVHSI_RETURN_IF_ERROR(exec("ALTER TABLE captures ADD COLUMN processing_code TEXT DEFAULT '';"));
  return OkStatus();
}

Status Catalogue::upsert(const CatalogueEntry& e, bool with_processing) {
  std::lock_guard lock(mutex_);
  const std::string sql = fmt::format(
      "INSERT INTO captures ({}) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?) ON CONFLICT(id) DO "
      "UPDATE "
      "SET "
      "state=excluded.state, kind=excluded.kind, mode=excluded.mode, subject_id=excluded.subject_id, "
      "session_id=excluded.session_id, notes=excluded.notes, started_at=excluded.started_at, "
      "finished_at=excluded.finished_at, error=excluded.error, references_from=excluded.references_from, "
      "files=excluded.files, bytes=excluded.bytes, steps_done=excluded.steps_done, "
      "steps_total=excluded.steps_total, run_id=excluded.run_id, run_stage=excluded.run_stage{}",
      kColumns,
      with_processing
          ? ", processing_state=excluded.processing_state, processing_error=excluded.processing_error, "
            "processing_finished_at=excluded.processing_finished_at, processing_code=excluded.processing_code"
          : "");
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &raw, nullptr) != SQLITE_OK)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  Stmt s(raw);
  int i = 1;
  const std::string state(toString(e.state)), kind(toString(e.kind)), mode(toString(e.mode));
  for (const std::string* v : {&e.id, &state, &kind, &mode, &e.subject_id, &e.session_id, &e.notes,
                               &e.started_at, &e.finished_at, &e.error, &e.references_from})
    sqlite3_bind_text(s.get(), i++, v->c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int(s.get(), i++, e.files);
  sqlite3_bind_int64(s.get(), i++, int64_t(e.bytes));
  sqlite3_bind_int(s.get(), i++, e.steps_done);
  sqlite3_bind_int(s.get(), i++, e.steps_total);
  const std::string processing(toString(e.processing_state));
  for (const std::string* v :
       {&processing, &e.processing_error, &e.processing_finished_at, &e.run_id, &e.run_stage})
    sqlite3_bind_text(s.get(), i++, v->c_str(), -1, SQLITE_TRANSIENT);
  const std::string code = e.processing_code ? absl::StatusCodeToString(*e.processing_code) : "";
  sqlite3_bind_text(s.get(), i++, code.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.get()) != SQLITE_DONE)
    return absl::InternalError(
        fmt::format("catalogue {}: cannot record capture {}: {}", path_.string(), e.id, sqlite3_errmsg(db_)));
  return OkStatus();
}

StatusOr<std::optional<CatalogueEntry>> Catalogue::get(const std::string& id) {
  std::lock_guard lock(mutex_);
  const std::string sql = fmt::format("SELECT {} FROM captures WHERE id = ?", kColumns);
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &raw, nullptr) != SQLITE_OK)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  Stmt s(raw);
  sqlite3_bind_text(s.get(), 1, id.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_ROW) {
    MVHSI_ASSIGN_OR_RETURN(CatalogueEntry e, readRow(s.get(), path_));
    return std::optional<CatalogueEntry>(std::move(e));
  }
  if (rc == SQLITE_DONE) return std::optional<CatalogueEntry>();
  return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
}

StatusOr<std::vector<CatalogueEntry>> Catalogue::list(const CatalogueQuery& q) {
  std::lock_guard lock(mutex_);
  std::string sql = fmt::format(
      "SELECT {} FROM captures WHERE (?1 = '' OR subject_id = ?1) AND (?2 = '' OR state = ?2) "
      "AND (?3 = '' OR kind = ?3) AND (?4 = '' OR session_id = ?4) AND (?5 = '' OR run_id = ?5) "
      "ORDER BY id DESC",
      kColumns);
  if (q.limit > 0) sql += fmt::format(" LIMIT {}", q.limit);
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &raw, nullptr) != SQLITE_OK)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  Stmt s(raw);
  sqlite3_bind_text(s.get(), 1, q.subject_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 2, q.state.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 3, q.kind.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 4, q.session_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 5, q.run_id.c_str(), -1, SQLITE_TRANSIENT);
  std::vector<CatalogueEntry> out;
  int rc;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    MVHSI_ASSIGN_OR_RETURN(CatalogueEntry e, readRow(s.get(), path_));
    out.push_back(std::move(e));
  }
  if (rc != SQLITE_DONE)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  return out;
}

StatusOr<std::vector<std::string>> Catalogue::ids() {
  MVHSI_ASSIGN_OR_RETURN(auto rows, list());
  std::vector<std::string> out;
  for (const auto& r : rows) out.push_back(r.id);
  return out;
}

Status Catalogue::remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db_, "DELETE FROM captures WHERE id = ?", -1, &raw, nullptr) != SQLITE_OK)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  Stmt s(raw);
  sqlite3_bind_text(s.get(), 1, id.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.get()) != SQLITE_DONE)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  return OkStatus();
}

Status Catalogue::setProcessing(const std::string& id, capture::ProcessingState processing,
                                const std::string& error, const std::string& finished_at,
                                std::optional<absl::StatusCode> code) {
  const std::string state(toString(processing));
  const std::string code_name = code ? absl::StatusCodeToString(*code) : "";
  std::lock_guard lock(mutex_);
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(
          db_,
          "UPDATE captures SET processing_state = ?, processing_error = ?, processing_finished_at = ?, "
          "processing_code = ? WHERE id = ?",
          -1, &raw, nullptr) != SQLITE_OK)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  Stmt s(raw);
  sqlite3_bind_text(s.get(), 1, state.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 2, error.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 3, finished_at.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 4, code_name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.get(), 5, id.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.get()) != SQLITE_DONE)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  if (sqlite3_changes(db_) == 0) return absl::NotFoundError(fmt::format("catalogue: no capture {}", id));
  return OkStatus();
}

StatusOr<std::vector<std::string>> Catalogue::referencing(const std::string& id) {
  std::lock_guard lock(mutex_);
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT id FROM captures WHERE references_from = ? ORDER BY id", -1, &raw,
                         nullptr) != SQLITE_OK)
    return absl::InternalError(fmt::format("catalogue {}: {}", path_.string(), sqlite3_errmsg(db_)));
  Stmt s(raw);
  sqlite3_bind_text(s.get(), 1, id.c_str(), -1, SQLITE_TRANSIENT);
  std::vector<std::string> out;
  while (sqlite3_step(s.get()) == SQLITE_ROW) out.push_back(text(s.get(), 0));
  return out;
}

}  // namespace mvhsi::daemon
