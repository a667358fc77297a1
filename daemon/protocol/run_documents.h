// SPDX-License-Identifier: Apache-2.0
// The documents of a protocol run (docs/protocols.md, "Documents"): an append-only stream in the spirit of
// Bluesky's event model (start, descriptor, event, stop with exit_status), plus the documents a clinical
// protocol needs (stage, prompt, ack, interruption, warning, event_update with the processing results).
//
// On disk: <data root>/runs/<run id>/protocol.yaml (the protocol as run) and documents/NNNNNN-<name>.json,
// one file per document, each written atomically (temporary → fsync → rename → directory fsync), so after a
// crash every document that exists is complete and the stream ends with the last one written. A run without
// a stop document was interrupted; recoverInterruptedRuns() appends its stop (exit_status "fail").
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "core/base/status.h"

namespace mvhsi::daemon::protocol {

inline constexpr const char* kDocumentSchema = "mvhsi.run/1";

// Document names (the "name" of the envelope).
namespace doc {
inline constexpr const char* kStart = "start";
inline constexpr const char* kDescriptor = "descriptor";
inline constexpr const char* kStage = "stage";
inline constexpr const char* kPrompt = "prompt";
inline constexpr const char* kAck = "ack";
inline constexpr const char* kEvent = "event";
inline constexpr const char* kEventUpdate = "event_update";
inline constexpr const char* kInterruption = "interruption";
inline constexpr const char* kWarning = "warning";
inline constexpr const char* kStop = "stop";
}  // namespace doc

// One document: {"name": …, "seq": n, "run_id": …, "time": "…Z", "time_s": t, "doc": {…}}. `seq` counts from
// 1 in the order written; `time_s` is run time (seconds on the daemon's clock since the run started).
struct Document {
  std::string name;
  uint64_t seq = 0;
  std::string run_id;
  std::string time;  // UTC, ISO 8601 (the daemon's clock)
  double time_s = 0;
  nlohmann::json body = nlohmann::json::object();

  nlohmann::json toJson() const;
  static StatusOr<Document> fromJson(const nlohmann::json& j, const std::string& source);
  std::string fileName() const;  // "000007-event.json"
};

// "20261224T101530Z-3f9a0c": the run's UTC start plus 6 random hex digits (the capture-id scheme).
std::string makeRunId(Clock::WallTime start);
// The id of a run starting at `start` that sorts after `newest` (the last run id, or empty), even when the
// calendar clock was set back (nextCaptureId).
std::string nextRunId(Clock::WallTime start, const std::string& newest);
bool isValidRunId(const std::string& id);

// Where runs live under a data root.
class RunStore {
 public:
  explicit RunStore(std::filesystem::path data_root) : root_(std::move(data_root) / "runs") {}

  Status init() const;  // creates <data>/runs
  const std::filesystem::path& root() const { return root_; }
  std::filesystem::path runDir(const std::string& id) const { return root_ / id; }
  std::filesystem::path documentsDir(const std::string& id) const { return runDir(id) / "documents"; }
  // Run ids with a directory, sorted (oldest first).
  std::vector<std::string> list() const;
  // Every document of a run in order; NotFound for an unknown run, DataLoss naming a damaged file.
  StatusOr<std::vector<Document>> read(const std::string& id) const;
  // Files a client may download: protocol.yaml, documents/*, and anything else the run directory holds
  // (a report), relative paths, sorted.
  std::vector<std::string> files(const std::string& id) const;

 private:
  std::filesystem::path root_;
};

// Appends the documents of one run. Thread-safe; every append is durable before it returns, and is then
// handed to the observer (the live stream to clients).
class RunLog {
 public:
  using Observer = std::function<void(const Document&)>;

  // Creates the run directory (AlreadyExists if it does) and writes protocol.yaml.
  static StatusOr<std::unique_ptr<RunLog>> create(const RunStore& store, const std::string& run_id,
                                                  const std::string& protocol_text, Clock& clock,
                                                  Clock::TimePoint run_start);
  // Continues an existing run's stream (recovery): the next seq follows the last document.
  static StatusOr<std::unique_ptr<RunLog>> reopen(const RunStore& store, const std::string& run_id,
                                                  Clock& clock);

  const std::string& runId() const { return run_id_; }
  void setObserver(Observer observer);
  // Writes the next document; returns it as written (seq, time).
  StatusOr<Document> append(const std::string& name, nlohmann::json body);
  uint64_t count() const;
  double runTimeS() const;  // now on the run clock

 private:
  RunLog(std::filesystem::path dir, std::string run_id, Clock& clock, Clock::TimePoint start, uint64_t seq);

  std::filesystem::path dir_;
  std::string run_id_;
  Clock& clock_;
  Clock::TimePoint start_;
  mutable std::mutex mutex_;
  uint64_t seq_ = 0;
  Observer observer_;
};

// What a client sees of a past or running run, from its documents alone.
struct RunSummary {
  std::string id;
  std::string protocol, protocol_sha256;
  std::string subject_id, session_id, operator_name;
  std::string started_at, stopped_at;
  std::string exit_status;  // "" while running (no stop document), else success | abort | fail
  std::string reason;
  int captures = 0;  // event documents
  int stages_done = 0, stages_total = 0;
  uint64_t documents = 0;
};
RunSummary summarize(const std::string& id, const std::vector<Document>& docs);

// At start-up: every run without a stop document (the daemon died: kill -9, crash, power loss) gets one,
// exit_status "fail", with a reason naming when the last document was written. Returns the run ids.
StatusOr<std::vector<std::string>> recoverInterruptedRuns(const RunStore& store, Clock& clock);

}  // namespace mvhsi::daemon::protocol
