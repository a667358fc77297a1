// SPDX-License-Identifier: Apache-2.0
#include "daemon/auth/audit_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>

#include "core/base/atomic_file.h"
#include "core/base/hash_chain.h"
#include "core/capture/manifest.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

std::string codeName(int code) {
  static constexpr std::array<std::string_view, 17> kNames = {
      "OK",        "CANCELLED",      "UNKNOWN",           "INVALID_ARGUMENT",   "DEADLINE_EXCEEDED",
      "NOT_FOUND", "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION",
      "ABORTED",   "OUT_OF_RANGE",   "UNIMPLEMENTED",     "INTERNAL",           "UNAVAILABLE",
      "DATA_LOSS", "UNAUTHENTICATED"};
  return code >= 0 && code < int(kNames.size()) ? std::string(kNames[size_t(code)])
                                                : "CODE_" + std::to_string(code);
}

StatusOr<std::unique_ptr<AuditLog>> AuditLog::open(const fs::path& path, Clock& clock,
                                                   std::shared_ptr<spdlog::logger> log) {
  std::error_code ec;
  std::string tail;
  ChainReport existing;
  existing.head = std::string(kChainGenesis);  // a new log starts the chain
  if (fs::exists(path, ec)) {
    auto report = verifyChainFile(path);
    if (!report.ok()) return annotate(report.status(), "audit log");
    existing = std::move(*report);
    auto text = readFile(path);
    if (text.ok() && !text->empty() && text->back() != '\n') tail = "\n";  // end a torn line first
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0640);
  if (fd < 0)
    return absl::PermissionDeniedError(
        fmt::format("audit log {}: cannot open it for appending ({})", path.string(), strerror(errno)));
  std::unique_ptr<AuditLog> audit(new AuditLog(path, fd, clock, std::move(log)));
  std::lock_guard lock(audit->mutex_);
  audit->head_ = existing.head;
  audit->seq_ = existing.lines;
  if (!tail.empty() && ::write(fd, tail.data(), tail.size()) != ssize_t(tail.size()))
    return absl::DataLossError(fmt::format("audit log {}: cannot end its torn last line", path.string()));
  ojson details = {{"records_before", existing.lines}, {"head_before", existing.head}};
  if (!existing.intact()) {
    const auto& b = existing.breaks.front();
    audit->log_->error(
        "audit log {}: the chain is broken at line {} ({}); `mvhsi audit verify {}` lists every "
        "break. New lines continue the chain from the last line's hash.",
        path.string(), b.line, b.what, path.string());
    details["broken_at_line"] = b.line;
    details["break"] = b.what;
  }
  audit->append({{"event", "opened"}, {"details", details}}, true);
  return audit;
}

AuditLog::~AuditLog() {
  if (fd_ >= 0) {
    ::fdatasync(fd_);
    ::close(fd_);
  }
}

void AuditLog::record(const AuditRecord& r) {
  ojson body = ojson::object();
  body["principal"] = r.principal.empty() ? "anonymous" : r.principal;
  if (!r.certificate.empty() && r.certificate != r.principal) body["certificate"] = r.certificate;
  body["peer"] = r.peer.empty() ? "unknown" : r.peer;
  body["rpc"] = r.rpc;
  body["phase"] = r.phase;
  body["request"] = r.request;
  body["outcome"] = r.outcome;
  if (!r.message.empty()) body["message"] = r.message;
  std::lock_guard lock(mutex_);
  // Mutating requests are made durable; refusals are written at once but not synced, so that a flood of
  // refused calls cannot turn into a flood of disk flushes that slows a running capture.
  append(std::move(body), r.outcome == "OK" && r.phase == "finished");
}

void AuditLog::note(std::string_view event, ojson details) {
  std::lock_guard lock(mutex_);
  append({{"event", event}, {"details", std::move(details)}}, true);
}

void AuditLog::append(ojson body, bool durable) {
  ojson line = {{"seq", seq_ + 1}, {"time", capture::formatUtc(clock_.wallNow())}};
  for (auto& [k, v] : body.items()) line[k] = std::move(v);
  // Invalid UTF-8 from a client becomes U+FFFD rather than an exception.
  const std::string record = line.dump(-1, ' ', false, ojson::error_handler_t::replace);
  auto text = chainLine(head_, record);
  if (!text.ok()) {
    ++write_errors_;
    log_->error("audit log {}: {}", path_.string(), messageOf(text.status()));
    return;
  }
  const ssize_t n = ::write(fd_, text->data(), text->size());
  if (n != ssize_t(text->size())) {
    if (n > 0) (void)!::write(fd_, "\n", 1);  // the next line starts on a line of its own
    if (write_errors_++ == 0)
      log_->error("audit log {}: cannot append ({}); audit lines are being lost", path_.string(),
                  n < 0 ? strerror(errno) : "short write");
    return;
  }
  if (durable) ::fdatasync(fd_);
  head_ = chainHash(head_, record);
  ++seq_;
}

std::string AuditLog::head() const {
  std::lock_guard lock(mutex_);
  return head_;
}

uint64_t AuditLog::records() const {
  std::lock_guard lock(mutex_);
  return seq_;
}

uint64_t AuditLog::writeErrors() const {
  std::lock_guard lock(mutex_);
  return write_errors_;
}

}  // namespace mvhsi::daemon
