// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/cornerstone_protocol.h"

#include <cctype>
#include <cmath>
#include <cstdlib>

namespace mvhsi::drivers {

using Code = absl::StatusCode;
using transport::printable;

namespace {

constexpr auto kSlice = std::chrono::milliseconds(100);  // how often a long wait looks at its cancel token
constexpr auto kQuiet = std::chrono::milliseconds(50);
constexpr int kNotUnderstood = 1;

bool printableAscii(std::string_view s) {
  for (unsigned char c : s)
    if (c < 0x20 || c >= 0x7f) return false;
  return true;
}

std::optional<int> parseInt(const std::string& s) {
  if (s.empty() || s.size() > 3) return std::nullopt;
  for (char c : s)
    if (c < '0' || c > '9') return std::nullopt;
  return std::atoi(s.c_str());
}

std::string_view errorText(int code) {
  switch (code) {
    case 1:
      return "command not understood";
    case 2:
      return "bad parameter";
    case 3:
      return "destination position for wavelength motion not allowed";
    case 6:
      return "accessory not present";
    case 7:
      return "accessory already in the specified position";
    case 8:
      return "could not home the wavelength drive";
    case 9:
      return "label too long";
    case 0:
    case 10:
      return "system error";
    default:
      return "unknown error";
  }
}

}  // namespace

CornerstoneProtocol::CornerstoneProtocol(transport::SerialLink& link, Clock& clock, std::string who,
                                         CornerstoneTiming timing, bool crlf)
    : link_(link), clock_(clock), who_(std::move(who)), timing_(timing), terminator_(crlf ? "\r\n" : "\n") {}

Status CornerstoneProtocol::send(std::string_view statement) {
  echo_garbled_ = false;
  MVHSI_RETURN_IF_ERROR(annotate(link_.write(fmt::format("{}{}", statement, terminator_)), who_));
  auto echo = link_.readLine("\r\n", timing_.answer_timeout);
  if (echo.ok() && *echo == statement) return OkStatus();
  if (!echo.ok()) {
    if (echo.status().code() == Code::kDeadlineExceeded && link_.buffered().empty())
      return Status(
          Code::kUnavailable,
          fmt::format("{}: no echo of '{}' ({}): is the monochromator on, set to 9600 baud, and its "
                      "RS-232 echo on?",
                      who_, printable(statement), messageOf(echo.status())));
    return annotate(echo.status(), who_);
  }
  // A garbled echo: whether the statement itself arrived intact, its status byte tells.
  echo_garbled_ = true;
  ++link_.stats().garbled;
  return OkStatus();
}

StatusOr<std::string> CornerstoneProtocol::readLine(std::string_view what, std::chrono::nanoseconds timeout) {
  auto line = link_.readLine("\r\n", timeout);
  if (!line.ok()) return annotate(line.status(), fmt::format("{}: {}", who_, what));
  return line;
}

Status CornerstoneProtocol::mapError(int code, std::string_view after) const {
  const std::string text =
      fmt::format("{}: '{}' failed: error {} ({})", who_, printable(after), code, errorText(code));
  switch (code) {
    case 2:
    case 9:
      return Status(Code::kInvalidArgument, text);
    case 3:
      return Status(Code::kOutOfRange, text + ": outside what the installed grating allows");
    case 6:
      return Status(Code::kFailedPrecondition, text);
    case 8:
      return Status(Code::kInternal, text + ": power-cycle the monochromator");
    default:
      return Status(Code::kInternal, text);
  }
}

StatusOr<int> CornerstoneProtocol::errorCodeOf(const std::string& status_line, std::string_view after) {
  const auto status = parseInt(status_line);
  if (!status) {
    ++link_.stats().garbled;
    return Status(Code::kDataLoss, fmt::format("{}: garbled status byte after '{}': '{}'", who_,
                                               printable(after), printable(status_line)));
  }
  if (*status == 0) return 0;
  // Bit 5 set: the error code says what went wrong (reading it clears it).
  MVHSI_RETURN_IF_ERROR(send("ERROR?"));
  MVHSI_ASSIGN_OR_RETURN(std::string code_line, readLine("answer to 'ERROR?'", timing_.answer_timeout));
  MVHSI_ASSIGN_OR_RETURN(std::string ignored, readLine("status byte of 'ERROR?'", timing_.answer_timeout));
  (void)ignored;
  const auto code = parseInt(code_line);
  if (!code)
    return Status(Code::kDataLoss, fmt::format("{}: garbled error code after '{}': '{}'", who_,
                                               printable(after), printable(code_line)));
  // 7 "already in the specified position" asks for nothing to be done.
  return *code == 7 ? 0 : *code;
}

StatusOr<int> CornerstoneProtocol::readStatus(std::string_view after, std::chrono::nanoseconds timeout) {
  MVHSI_ASSIGN_OR_RETURN(std::string line, readLine(fmt::format("status byte of '{}'", after), timeout));
  return errorCodeOf(line, after);
}

StatusOr<std::string> CornerstoneProtocol::synchronise(Clock::TimePoint deadline, std::stop_token cancel) {
  pending_.reset();
  MVHSI_RETURN_IF_ERROR(annotate(link_.write(terminator_), who_));
  MVHSI_RETURN_IF_ERROR(annotate(link_.clearInput(kQuiet), who_));
  MVHSI_RETURN_IF_ERROR(
      annotate(link_.write(fmt::format("HANDSHAKE 1{}INFO?{}", terminator_, terminator_)), who_));
  bool echoed = false;
  bool heard = false;
  for (;;) {
    if (cancel.stop_requested()) return Status(Code::kAborted, fmt::format("{}: open cancelled", who_));
    const Clock::TimePoint now = clock_.now();
    if (now >= deadline)
      return Status(heard ? Code::kDeadlineExceeded : Code::kUnavailable,
                    fmt::format("{}: no answer to 'INFO?' {}: is the monochromator on, set to 9600 baud, and "
                                "its RS-232 echo on?",
                                who_, heard ? "after its echo" : "nor any echo"));
    // Silence for a whole answer timeout before anything came back: nobody is there.
    const auto wait = heard ? std::min<Clock::Duration>(kSlice, deadline - now)
                            : std::min<Clock::Duration>(timing_.answer_timeout, deadline - now);
    auto line = link_.readLine("\r\n", wait);
    if (!line.ok()) {
      if (line.status().code() != Code::kDeadlineExceeded) return annotate(line.status(), who_);
      if (!heard && link_.buffered().empty())
        return Status(
            Code::kUnavailable,
            fmt::format("{}: no echo of 'HANDSHAKE 1' ({}): is the monochromator on, set to 9600 baud, "
                        "and its RS-232 echo on?",
                        who_, messageOf(line.status())));
      continue;
    }
    heard = true;
    if (*line == "INFO?") {
      echoed = true;
      continue;
    }
    // Before INFO?'s echo: the echo of HANDSHAKE 1 and leftovers; after it, status bytes of what was
    // queued before it. Its answer is the first line that is neither.
    if (!echoed || parseInt(*line)) continue;
    const std::string answer = *line;
    MVHSI_ASSIGN_OR_RETURN(std::string status, readLine("status byte of 'INFO?'", timing_.answer_timeout));
    MVHSI_ASSIGN_OR_RETURN(int stale, errorCodeOf(status, "INFO?"));
    (void)stale;
    return answer;
  }
}

Status CornerstoneProtocol::command(std::string_view statement) {
  for (int attempt = 0;; ++attempt) {
    MVHSI_RETURN_IF_ERROR(send(statement));
    const bool echo_garbled = echo_garbled_;  // before ERROR? sends its own statement
    MVHSI_ASSIGN_OR_RETURN(int code, readStatus(statement, timing_.answer_timeout));
    if (code == 0) return OkStatus();
    // Not understood after a garbled echo: the statement was garbled on its way in. Once more.
    if (code == kNotUnderstood && echo_garbled && attempt == 0) {
      ++link_.stats().recoveries;
      continue;
    }
    return mapError(code, statement);
  }
}

StatusOr<std::string> CornerstoneProtocol::query(std::string_view statement) {
  for (int attempt = 0;; ++attempt) {
    MVHSI_RETURN_IF_ERROR(send(statement));
    const bool echo_garbled = echo_garbled_;
    MVHSI_ASSIGN_OR_RETURN(std::string first,
                           readLine(fmt::format("answer to '{}'", statement), timing_.answer_timeout));
    // A failed query has no answer, only the status "20": no second line follows it.
    auto second = link_.readLine("\r\n", timing_.answer_timeout);
    int code = 0;
    std::string answer = first;
    if (second.ok()) {
      MVHSI_ASSIGN_OR_RETURN(code, errorCodeOf(*second, statement));
    } else if (second.status().code() == Code::kDeadlineExceeded && link_.buffered().empty() &&
               first == "20") {
      MVHSI_ASSIGN_OR_RETURN(code, errorCodeOf(first, statement));
      answer.clear();
    } else {
      return annotate(second.status(), fmt::format("{}: status byte of '{}'", who_, statement));
    }
    const bool garbled = !printableAscii(answer) || (code == kNotUnderstood && echo_garbled);
    if (garbled && attempt == 0) {
      ++link_.stats().recoveries;
      MVHSI_RETURN_IF_ERROR(annotate(link_.clearInput(std::chrono::milliseconds(50)), who_));
      continue;
    }
    if (code != 0) return mapError(code, statement);
    if (garbled)
      return Status(Code::kDataLoss, fmt::format("{}: garbled answer to '{}' twice: '{}'", who_,
                                                 printable(statement), printable(answer)));
    return answer;
  }
}

Status CornerstoneProtocol::start(std::string_view statement) {
  if (pending_)
    return Status(Code::kInternal,
                  fmt::format("{}: '{}' started while '{}' runs", who_, statement, *pending_));
  MVHSI_RETURN_IF_ERROR(send(statement));
  pending_ = std::string(statement);
  pending_echo_garbled_ = echo_garbled_;
  return OkStatus();
}

Status CornerstoneProtocol::finish(Clock::TimePoint deadline, std::stop_token cancel) {
  if (!pending_) return OkStatus();
  bool resent = false;
  for (;;) {
    if (cancel.stop_requested())
      return Status(Code::kAborted, fmt::format("{}: cancelled while waiting for '{}'", who_, *pending_));
    const Clock::TimePoint now = clock_.now();
    if (now >= deadline)
      return Status(Code::kDeadlineExceeded,
                    fmt::format("{}: '{}' not complete within {:.0f} s (move_timeout_s)", who_, *pending_,
                                std::chrono::duration<double>(timing_.move_timeout).count()));
    auto line = link_.readLine("\r\n", std::min<Clock::Duration>(kSlice, deadline - now));
    if (!line.ok()) {
      if (line.status().code() == Code::kDeadlineExceeded) {
        --link_.stats().timeouts;  // a slice, not a timeout
        continue;
      }
      return annotate(line.status(), who_);
    }
    const std::string statement = *pending_;
    pending_.reset();
    MVHSI_ASSIGN_OR_RETURN(int code, errorCodeOf(*line, statement));
    if (code == 0) return OkStatus();
    if (code == kNotUnderstood && pending_echo_garbled_ && !resent) {
      ++link_.stats().recoveries;
      resent = true;
      MVHSI_RETURN_IF_ERROR(start(statement));
      continue;
    }
    return mapError(code, statement);
  }
}

void CornerstoneProtocol::sendBestEffort(std::string_view statement) noexcept {
  if (!link_.write(fmt::format("{}{}", statement, terminator_)).ok()) return;
  (void)link_.readLine("\r\n", timing_.answer_timeout);
}

StatusOr<double> CornerstoneProtocol::wavelength() {
  MVHSI_ASSIGN_OR_RETURN(std::string answer, query("WAVE?"));
  char* end = nullptr;
  const double v = std::strtod(answer.c_str(), &end);
  if (answer.empty() || end != answer.c_str() + answer.size() || !std::isfinite(v))
    return Status(Code::kDataLoss, fmt::format("{}: 'WAVE?' answered '{}'", who_, printable(answer)));
  return v;
}

StatusOr<bool> CornerstoneProtocol::shutterOpen() {
  MVHSI_ASSIGN_OR_RETURN(std::string answer, query("SHUTTER?"));
  const char c = answer.size() == 1 ? char(std::toupper(uint8_t(answer[0]))) : '?';
  if (c == 'O') return true;
  if (c == 'C') return false;
  return Status(Code::kDataLoss, fmt::format("{}: 'SHUTTER?' answered '{}'", who_, printable(answer)));
}

}  // namespace mvhsi::drivers
