// SPDX-License-Identifier: Apache-2.0
// The Cornerstone 130/260 monochromator's RS-232 statements (manuals MCS260 §16, CS260B / CS130B §15), in
// handshake mode: each statement is echoed (the echo is checked), a query's answer follows on its own line,
// then the status byte: "00" when the statement is complete, "20" on an error, whose code ERROR? reads. So a
// GOWAVE reports its arrival, and a long move gets its own timeout (foxtrot's cornerstone260 driver allows
// 120 s). A move can be started and finished separately, so the caller may do other work meanwhile.
// No echo at all is Unavailable (off, wrong baud rate, echo off). Errors start with `who` ("ol490
// (cornerstone)").
#pragma once

#include <chrono>
#include <optional>
#include <stop_token>
#include <string>

#include "core/base/clock.h"
#include "drivers/transport/serial_link.h"

namespace mvhsi::drivers {

struct CornerstoneTiming {
  std::chrono::nanoseconds answer_timeout = std::chrono::seconds(1);
  std::chrono::nanoseconds move_timeout = std::chrono::seconds(120);
};

class CornerstoneProtocol {
 public:
  // `crlf`: end statements with CR LF (the B models' examples) instead of LF (MCS260).
  CornerstoneProtocol(transport::SerialLink& link, Clock& clock, std::string who, CornerstoneTiming timing,
                      bool crlf);

  // Starts a connection: ends a half statement a previous client left (a blank line), selects handshake
  // mode, then sends INFO? and skips whatever arrives before its answer: stale status bytes, and a move
  // still running from before (waited for until `deadline`). Returns INFO?'s answer; an error pending from
  // before is read and so cleared, not reported.
  StatusOr<std::string> synchronise(Clock::TimePoint deadline, std::stop_token cancel);
  // A statement and its status byte within answer_timeout.
  Status command(std::string_view statement);
  // A query: its answer line (then the status byte).
  StatusOr<std::string> query(std::string_view statement);

  // A long statement (GOWAVE, GRAT): sent and echoed now, its status byte read by finish().
  Status start(std::string_view statement);
  // Reads the status byte of the started statement by `deadline`, in short slices so `cancel` is honoured
  // (Aborted leaves it pending: call finish() again).
  Status finish(Clock::TimePoint deadline, std::stop_token cancel);
  bool pending() const { return pending_.has_value(); }

  // For close(): sends `statement` and waits for its echo (answer_timeout at most), not for its status: a
  // move may still be running. Errors are ignored: the line may already be dead.
  void sendBestEffort(std::string_view statement) noexcept;

  StatusOr<double> wavelength();
  StatusOr<bool> shutterOpen();

 private:
  Status send(std::string_view statement);  // statement + terminator, then the echo
  // 0 for a "00" status line, else the error code ERROR? reads.
  StatusOr<int> errorCodeOf(const std::string& status_line, std::string_view after);
  StatusOr<int> readStatus(std::string_view after, std::chrono::nanoseconds timeout);
  Status mapError(int code, std::string_view after) const;
  StatusOr<std::string> readLine(std::string_view what, std::chrono::nanoseconds timeout);

  transport::SerialLink& link_;
  Clock& clock_;
  std::string who_;
  CornerstoneTiming timing_;
  std::string terminator_;
  std::optional<std::string> pending_;
  bool echo_garbled_ = false;          // of the last statement sent
  bool pending_echo_garbled_ = false;  // of the started one
};

}  // namespace mvhsi::drivers
