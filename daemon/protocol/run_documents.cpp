// SPDX-License-Identifier: Apache-2.0
#include "daemon/protocol/run_documents.h"

#include <algorithm>

#include "core/base/atomic_file.h"
#include "daemon/storage/capture_store.h"

namespace mvhsi::daemon::protocol {

namespace fs = std::filesystem;
using nlohmann::json;

nlohmann::json Document::toJson() const {
  return json{{"schema", kDocumentSchema}, {"name", name}, {"seq", seq}, {"run_id", run_id}, {"time", time},
              {"time_s", time_s},          {"doc", body}};
}

StatusOr<Document> Document::fromJson(const nlohmann::json& j, const std::string& source) {
  try {
    Document d;
    d.name = j.at("name").get<std::string>();
    d.seq = j.at("seq").get<uint64_t>();
    d.run_id = j.at("run_id").get<std::string>();
    d.time = j.value("time", "");
    d.time_s = j.value("time_s", 0.0);
    d.body = j.at("doc");
    return d;
  } catch (const json::exception& e) {
    return absl::DataLossError(fmt::format("{}: not a run document ({})", source, e.what()));
  }
}

std::string Document::fileName() const { return fmt::format("{:06d}-{}.json", seq, name); }

std::string makeRunId(Clock::WallTime start) { return makeCaptureId(start); }
std::string nextRunId(Clock::WallTime start, const std::string& newest) {
  return nextCaptureId(start, newest);
}
bool isValidRunId(const std::string& id) { return isValidCaptureId(id); }

Status RunStore::init() const {
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec)
    return absl::PermissionDeniedError(
        fmt::format("cannot create {}: {}; check the data root's permissions", root_.string(), ec.message()));
  return OkStatus();
}

std::vector<std::string> RunStore::list() const {
  std::vector<std::string> ids;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(root_, ec)) {
    const std::string name = e.path().filename().string();
    if (e.is_directory() && isValidRunId(name)) ids.push_back(name);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

StatusOr<std::vector<Document>> RunStore::read(const std::string& id) const {
  if (!isValidRunId(id)) return absl::InvalidArgumentError(fmt::format("'{}' is not a run id", id));
  const fs::path dir = documentsDir(id);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return absl::NotFoundError(fmt::format("no run {} (mvhsictl protocol list shows the runs)", id));
  std::vector<fs::path> paths;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().extension() == ".json" && !isAtomicWriteTemporary(e.path()))
      paths.push_back(e.path());
  std::sort(paths.begin(), paths.end());
  std::vector<Document> docs;
  for (const auto& p : paths) {
    MVHSI_ASSIGN_OR_RETURN(std::string text, readFile(p));
    json j = json::parse(text, nullptr, false);
    if (j.is_discarded())
      return absl::DataLossError(fmt::format("{}: not JSON (damaged outside the daemon?)", p.string()));
    MVHSI_ASSIGN_OR_RETURN(Document d, Document::fromJson(j, p.string()));
    docs.push_back(std::move(d));
  }
  return docs;
}

std::vector<std::string> RunStore::files(const std::string& id) const {
  std::vector<std::string> out;
  if (!isValidRunId(id)) return out;
  const fs::path dir = runDir(id);
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (!it->is_regular_file() || isAtomicWriteTemporary(it->path())) continue;
    out.push_back(fs::relative(it->path(), dir).generic_string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

RunLog::RunLog(fs::path dir, std::string run_id, Clock& clock, Clock::TimePoint start, uint64_t seq)
    : dir_(std::move(dir)), run_id_(std::move(run_id)), clock_(clock), start_(start), seq_(seq) {}

StatusOr<std::unique_ptr<RunLog>> RunLog::create(const RunStore& store, const std::string& run_id,
                                                 const std::string& protocol_text, Clock& clock,
                                                 Clock::TimePoint run_start) {
  MVHSI_RETURN_IF_ERROR(store.init());
  const fs::path dir = store.runDir(run_id);
  std::error_code ec;
  if (!fs::create_directory(dir, ec))
    return ec ? absl::PermissionDeniedError(fmt::format("cannot create {}: {}", dir.string(), ec.message()))
              : absl::AlreadyExistsError(fmt::format("run {} exists already", run_id));
  fs::create_directory(store.documentsDir(run_id), ec);
  if (ec)
    return absl::PermissionDeniedError(
        fmt::format("cannot create documents of run {}: {}", run_id, ec.message()));
  MVHSI_RETURN_IF_ERROR(fsyncDirectory(store.root()));
  MVHSI_RETURN_IF_ERROR(writeFileAtomic(dir / "protocol.yaml", protocol_text));
  return std::unique_ptr<RunLog>(new RunLog(store.documentsDir(run_id), run_id, clock, run_start, 0));
}

StatusOr<std::unique_ptr<RunLog>> RunLog::reopen(const RunStore& store, const std::string& run_id,
                                                 Clock& clock) {
  MVHSI_ASSIGN_OR_RETURN(auto docs, store.read(run_id));
  const uint64_t seq = docs.empty() ? 0 : docs.back().seq;
  const double last_s = docs.empty() ? 0 : docs.back().time_s;
  const auto start =
      clock.now() - std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double>(last_s));
  return std::unique_ptr<RunLog>(new RunLog(store.documentsDir(run_id), run_id, clock, start, seq));
}

void RunLog::setObserver(Observer observer) {
  std::lock_guard lock(mutex_);
  observer_ = std::move(observer);
}

uint64_t RunLog::count() const {
  std::lock_guard lock(mutex_);
  return seq_;
}

double RunLog::runTimeS() const { return std::chrono::duration<double>(clock_.now() - start_).count(); }

StatusOr<Document> RunLog::append(const std::string& name, nlohmann::json body) {
  std::lock_guard lock(mutex_);
  Document d;
  d.name = name;
  d.seq = seq_ + 1;
  d.run_id = run_id_;
  d.time = formatUtc(clock_.wallNow());
  d.time_s = runTimeS();
  d.body = std::move(body);
  MVHSI_RETURN_IF_ERROR(writeFileAtomic(dir_ / d.fileName(), d.toJson().dump(2) + "\n"));
  seq_ = d.seq;
  if (observer_) observer_(d);
  return d;
}

RunSummary summarize(const std::string& id, const std::vector<Document>& docs) {
  RunSummary s;
  s.id = id;
  s.documents = docs.size();
  for (const Document& d : docs) {
    const json& b = d.body;
    if (d.name == doc::kStart) {
      const json pr = b.value("protocol", json::object());
      s.protocol = pr.value("name", "");
      s.protocol_sha256 = pr.value("sha256", "");
      s.subject_id = b.value("subject_id", "");
      s.session_id = b.value("session_id", "");
      s.operator_name = b.value("operator", "");
      s.started_at = d.time;
      if (b.contains("stages") && b["stages"].is_array()) s.stages_total = int(b["stages"].size());
    } else if (d.name == doc::kEvent) {
      ++s.captures;
    } else if (d.name == doc::kStage && b.value("phase", "") == "end") {
      ++s.stages_done;
    } else if (d.name == doc::kStop) {
      s.exit_status = b.value("exit_status", "");
      s.reason = b.value("reason", "");
      s.stopped_at = d.time;
    }
  }
  return s;
}

StatusOr<std::vector<std::string>> recoverInterruptedRuns(const RunStore& store, Clock& clock) {
  std::vector<std::string> recovered;
  for (const std::string& id : store.list()) {
    // Torn temporaries of the crash: never part of the stream.
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(store.documentsDir(id), ec))
      if (isAtomicWriteTemporary(e.path())) fs::remove(e.path(), ec);
    auto docs = store.read(id);
    if (!docs.ok()) continue;  // a damaged run stays as it is: GetRun reports its DataLoss error
    const bool stopped =
        std::any_of(docs->begin(), docs->end(), [](const Document& d) { return d.name == doc::kStop; });
    if (stopped) continue;
    MVHSI_ASSIGN_OR_RETURN(auto log, RunLog::reopen(store, id, clock));
    const std::string last = docs->empty() ? "" : docs->back().time;
    int captures = 0;
    for (const Document& d : *docs) captures += d.name == doc::kEvent;
    json stop = {
        {"exit_status", "fail"},
        {"reason",
         fmt::format("the daemon stopped during the run (crash, kill -9 or power loss){}; marked failed "
                     "when it started again",
                     last.empty() ? "" : ", after the document of " + last)},
        {"num_events", {{"captures", captures}}},
        {"recovered", true}};
    MVHSI_RETURN_IF_ERROR(log->append(doc::kStop, std::move(stop)).status());
    recovered.push_back(id);
  }
  return recovered;
}

}  // namespace mvhsi::daemon::protocol
