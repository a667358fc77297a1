// SPDX-License-Identifier: Apache-2.0
// The audit trail: one hash-chained line (core/base/hash_chain.h) per mutating request and per refusal, with
// the time, the principal (token name or certificate subject), the peer address, the RPC, the request's key
// fields and the outcome. Appended only; `mvhsi audit verify FILE` checks the chain. Subject ids are the
// pseudonymous ids clients send: mvhsid never asks for names (docs/security.md).
#pragma once

#include <spdlog/logger.h>

#include <filesystem>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#include "core/base/clock.h"
#include "core/base/status.h"

namespace mvhsi::daemon {

struct AuditRecord {
  std::string principal;    // "" = anonymous
  std::string certificate;  // the verified client certificate's subject, when it is not the principal
  std::string peer;         // "ipv4:10.1.2.3:5123"; "" when gRPC does not tell (refusals before the call)
  std::string rpc;          // "Captures/StartCapture"
  std::string phase;        // "received" (a stream that runs on) or "finished"
  nlohmann::ordered_json request = nlohmann::ordered_json::object();
  std::string outcome;  // a gRPC code name: "OK", "PERMISSION_DENIED", …
  std::string message;  // the refusal's or the error's message
};

class AuditLog {
 public:
  // Opens (creating it, mode 0640) and checks the existing chain, which the new lines extend. A broken
  // chain does not stop the daemon: it is logged as an error and noted in the log's next line.
  static StatusOr<std::unique_ptr<AuditLog>> open(const std::filesystem::path& path, Clock& clock,
                                                  std::shared_ptr<spdlog::logger> log);
  ~AuditLog();
  AuditLog(const AuditLog&) = delete;
  AuditLog& operator=(const AuditLog&) = delete;

  // Never fails its caller: a write error is logged (once per kind) and counted.
  void record(const AuditRecord& r);
  // A line about the daemon itself ("started", "stopping"), with its own fields.
  void note(std::string_view event, nlohmann::ordered_json details = nlohmann::ordered_json::object());
  std::string head() const;
  uint64_t records() const;
  uint64_t writeErrors() const;
  const std::filesystem::path& path() const { return path_; }

 private:
  AuditLog(std::filesystem::path path, int fd, Clock& clock, std::shared_ptr<spdlog::logger> log)
      : path_(std::move(path)), fd_(fd), clock_(clock), log_(std::move(log)) {}
  void append(nlohmann::ordered_json body, bool durable);  // mutex_ held

  std::filesystem::path path_;
  int fd_;
  Clock& clock_;
  std::shared_ptr<spdlog::logger> log_;
  mutable std::mutex mutex_;
  std::string head_;
  uint64_t seq_ = 0;
  uint64_t write_errors_ = 0;
};

// The gRPC code name of a status code ("PERMISSION_DENIED").
std::string codeName(int code);

}  // namespace mvhsi::daemon
