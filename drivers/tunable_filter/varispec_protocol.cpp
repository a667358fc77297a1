// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/varispec_protocol.h"

#include <cctype>
#include <cstdlib>
#include <sstream>

namespace mvhsi::drivers {

using Code = absl::StatusCode;
using transport::printable;

namespace {

constexpr char kEsc = 0x1b;
constexpr auto kEscLatency = std::chrono::milliseconds(30);  // manual: up to 20 ms, plus stragglers

std::string_view errorText(int code) {
  switch (code) {
    case 1:
      return "syntax error";
    case 2:
      return "attempt to set a read-only parameter";
    case 3:
      return "bad E (exercise) argument";
    case 4:
      return "wavelength or palette set while the filter is not initialised";
    case 5:
      return "bad I (initialise) argument";
    case 6:
      return "mode error";
    case 7:
      return "bad M (mode) argument";
    case 8:
      return "error calculating the liquid-crystal drive levels (internal)";
    case 9:
      return "palette not defined";
    case 10:
      return "palette not prepared (internal)";
    case 11:
      return "palette element out of range";
    case 12:
      return "wavelength out of range";
    case 13:
      return "liquid-crystal drive level out of range (internal)";
    case 14:
      return "jump wavelength step too large";
    case 17:
      return "bad G (go) argument";
    default:
      return "unknown error";
  }
}

}  // namespace

std::vector<double> varispecAnswerNumbers(std::string_view line) {
  std::string s(line);
  size_t i = 0;
  while (i < s.size() && std::isspace(uint8_t(s[i]))) ++i;
  if (i < s.size() && std::isalpha(uint8_t(s[i]))) ++i;
  std::istringstream in(s.substr(i));
  std::vector<double> out;
  std::string token;
  while (in >> token) {
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);
    if (end != token.c_str() + token.size()) break;
    out.push_back(v);
  }
  return out;
}

VarispecProtocol::VarispecProtocol(transport::SerialLink& link, Clock& clock, std::string who,
                                   VarispecTiming timing)
    : link_(link), clock_(clock), who_(std::move(who)), timing_(timing) {}

Status VarispecProtocol::garbled(std::string_view sent, std::string_view got) const {
  return Status(Code::kDataLoss,
                fmt::format("{}: garbled answer to '{}' twice (got '{}'): check the cable and the baud rate",
                            who_, printable(sent), printable(got)));
}

Status VarispecProtocol::recover() {
  ++link_.stats().recoveries;
  return clearBuffer();
}

Status VarispecProtocol::clearBuffer() {
  MVHSI_RETURN_IF_ERROR(annotate(link_.write(std::string(1, kEsc)), who_));
  return annotate(link_.clearInput(kEscLatency), who_);
}

Status VarispecProtocol::noAnswer(std::string_view sent, const Status& why) const {
  return Status(
      Code::kUnavailable,
      fmt::format("{}: no answer to '{}' ({}): is the controller powered, and is the baud rate right "
                  "(9600 unless switched to 115200)?",
                  who_, printable(sent), messageOf(why)));
}

Status VarispecProtocol::command(std::string_view command) {
  std::string got;
  for (int attempt = 0; attempt < 2; ++attempt) {
    MVHSI_RETURN_IF_ERROR(annotate(link_.write(fmt::format("{}\r", command)), who_));
    auto echo = link_.readLine("\r\n", timing_.answer_timeout);
    if (echo.ok() && *echo == command) return OkStatus();
    if (!echo.ok()) {
      if (echo.status().code() == Code::kUnavailable) return annotate(echo.status(), who_);
      // Silence is a dead or mis-set line; a partial or wrong echo is noise worth one retry.
      if (echo.status().code() == Code::kDeadlineExceeded && link_.buffered().empty())
        return noAnswer(command, echo.status());
    }
    got = echo.ok() ? *echo : link_.buffered();
    ++link_.stats().garbled;
    MVHSI_RETURN_IF_ERROR(recover());
  }
  return garbled(command, got);
}

StatusOr<std::string> VarispecProtocol::query(std::string_view command) {
  MVHSI_RETURN_IF_ERROR(this->command(command));
  auto answer = link_.readLine("\r\n", timing_.answer_timeout);
  if (!answer.ok()) return annotate(answer.status(), fmt::format("{}: answer to '{}'", who_, command));
  return answer;
}

StatusOr<std::string> VarispecProtocol::immediate(char c) {
  const std::string sent(1, c);
  std::string got;
  for (int attempt = 0; attempt < 2; ++attempt) {
    MVHSI_RETURN_IF_ERROR(annotate(link_.write(sent), who_));
    auto answer = link_.readBytes(2, timing_.answer_timeout);
    if (answer.ok() && (*answer)[0] == c) return answer;
    if (!answer.ok()) {
      if (answer.status().code() == Code::kUnavailable) return annotate(answer.status(), who_);
      if (link_.buffered().empty()) return noAnswer(sent, answer.status());
    }
    got = answer.ok() ? *answer : link_.buffered();
    ++link_.stats().garbled;
    MVHSI_RETURN_IF_ERROR(recover());
  }
  return garbled(sent, got);
}

StatusOr<VarispecStatus> VarispecProtocol::status() {
  for (int attempt = 0; attempt < 2; ++attempt) {
    MVHSI_ASSIGN_OR_RETURN(std::string answer, immediate('@'));
    const uint8_t bits = uint8_t(answer[1]);
    // Bit 7 is always 1 and bit 8 always 0: anything else is line noise.
    if ((bits & 0xc0) == 0x40) return VarispecStatus{bits};
    ++link_.stats().garbled;
    MVHSI_RETURN_IF_ERROR(recover());
  }
  return garbled("@", "an invalid status character");
}

StatusOr<bool> VarispecProtocol::busy() {
  for (int attempt = 0; attempt < 2; ++attempt) {
    MVHSI_ASSIGN_OR_RETURN(std::string answer, immediate('!'));
    if (answer[1] == '<') return true;
    if (answer[1] == '>') return false;
    ++link_.stats().garbled;
    MVHSI_RETURN_IF_ERROR(recover());
  }
  return garbled("!", "neither '<' nor '>'");
}

Status VarispecProtocol::errorFromCode(int code, std::string_view after) const {
  const std::string text = fmt::format("{}: the controller reports error {} ({}) after '{}'", who_, code,
                                       errorText(code), printable(after));
  switch (code) {
    case 12:
      return Status(Code::kOutOfRange, text);
    case 4:
      return Status(Code::kFailedPrecondition, text + ": reopen the device to initialise it");
    case 9:
    case 11:
      return Status(Code::kFailedPrecondition, text + ": load the sequence first");
    case 8:
    case 10:
    case 13:
      return Status(Code::kInternal, text + ": power-cycle the controller if it persists");
    default:
      return Status(Code::kInternal, text);
  }
}

Status VarispecProtocol::checkError(std::string_view after) {
  MVHSI_ASSIGN_OR_RETURN(VarispecStatus s, status());
  if (!s.error()) return OkStatus();
  MVHSI_ASSIGN_OR_RETURN(std::string answer, query("R?"));
  MVHSI_RETURN_IF_ERROR(command("R1"));
  const std::vector<double> n = varispecAnswerNumbers(answer);
  return errorFromCode(n.empty() ? -1 : int(n[0]), after);
}

Status VarispecProtocol::waitIdle(Clock::TimePoint deadline, std::chrono::nanoseconds poll,
                                  std::stop_token cancel, std::string_view what) {
  for (;;) {
    MVHSI_ASSIGN_OR_RETURN(bool is_busy, busy());
    if (!is_busy) return OkStatus();
    const Clock::TimePoint now = clock_.now();
    if (now >= deadline) return Status(Code::kDeadlineExceeded, fmt::format("{}: {}", who_, what));
    if (!clock_.sleepUntil(std::min(deadline, now + poll), cancel) || cancel.stop_requested())
      return Status(Code::kAborted, fmt::format("{}: cancelled while waiting ({})", who_, what));
  }
}

Status VarispecProtocol::initialise(const std::function<void(VarispecInitPhase)>& progress,
                                    std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(command("B0"));
  MVHSI_RETURN_IF_ERROR(command("G0"));
  const Clock::TimePoint deadline = clock_.now() + timing_.init_timeout;
  const std::string too_long =
      fmt::format("initialisation (I1 ≈ 30 s, E1 ≈ 12 s) not finished after {:.0f} s (init_timeout_s)",
                  std::chrono::duration<double>(timing_.init_timeout).count());
  bool cleared_stale_error = false;
  // At most: a stale error, I1, E1 and the final check.
  for (int round = 0; round < 5; ++round) {
    MVHSI_ASSIGN_OR_RETURN(VarispecStatus s, status());
    if (s.error()) {
      // An error from before we connected (power-up noise, a previous client) is cleared once.
      Status st = checkError("power-up");
      if (cleared_stale_error) return st;
      cleared_stale_error = true;
      continue;
    }
    // Initialise before exercising: I1 is the power-up sequence and tuning needs it (error 4).
    if (!s.initialised() || !s.exercised()) {
      const bool init = !s.initialised();
      if (progress) progress(init ? VarispecInitPhase::Initialising : VarispecInitPhase::Exercising);
      MVHSI_RETURN_IF_ERROR(command(init ? "I1" : "E1"));
      MVHSI_RETURN_IF_ERROR(waitIdle(deadline, timing_.init_poll, cancel, too_long));
      continue;
    }
    if (progress) progress(VarispecInitPhase::Ready);
    return OkStatus();
  }
  return Status(Code::kInternal, fmt::format("{}: still not initialised and exercised after I1 and E1 "
                                             "(power-cycle the controller)",
                                             who_));
}

StatusOr<VarispecVersion> VarispecProtocol::version() {
  MVHSI_ASSIGN_OR_RETURN(std::string answer, query("V?"));
  std::istringstream in(answer);
  std::string letter, firmware, lo, hi, serial;
  in >> letter >> firmware >> lo >> hi >> serial;
  const std::vector<double> n = varispecAnswerNumbers(answer);
  if (n.size() < 4 || !(n[1] > 0 && n[2] > n[1]))
    return Status(Code::kDataLoss,
                  fmt::format("{}: unexpected answer to 'V?': '{}' (expected revision, shortest and longest "
                              "wavelength, serial number)",
                              who_, printable(answer)));
  return VarispecVersion{.firmware = firmware, .min_nm = n[1], .max_nm = n[2], .serial = serial};
}

StatusOr<std::optional<double>> VarispecProtocol::wavelength() {
  MVHSI_ASSIGN_OR_RETURN(std::string answer, query("W?"));
  if (answer.find('*') != std::string::npos) return std::optional<double>();
  const std::vector<double> n = varispecAnswerNumbers(answer);
  if (n.empty())
    return Status(Code::kDataLoss,
                  fmt::format("{}: unexpected answer to 'W?': '{}'", who_, printable(answer)));
  return std::optional<double>(n[0]);
}

Status VarispecProtocol::tune(double nm) {
  const std::string cmd = fmt::format("W {:.3f}", nm);
  MVHSI_RETURN_IF_ERROR(command(cmd));
  // An idle filter has carried W out by now; one still busy reports W's error at settled().
  return checkError(cmd);
}

Status VarispecProtocol::settled(std::string_view after, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(
      waitIdle(clock_.now() + timing_.command_timeout, timing_.busy_poll, cancel,
               fmt::format("still busy {:.0f} ms after '{}'",
                           std::chrono::duration<double, std::milli>(timing_.command_timeout).count(),
                           printable(after))));
  return checkError(after);
}

Status VarispecProtocol::loadPalette(const std::vector<double>& wavelengths_nm) {
  MVHSI_RETURN_IF_ERROR(command("C1"));
  for (size_t i = 0; i < wavelengths_nm.size(); ++i)
    MVHSI_RETURN_IF_ERROR(command(fmt::format("D{:.3f},{}", wavelengths_nm[i], i)));
  return settled("the palette definition", {});
}

Status VarispecProtocol::armPaletteSync() {
  MVHSI_RETURN_IF_ERROR(command("M0"));
  MVHSI_RETURN_IF_ERROR(command("G1"));
  MVHSI_RETURN_IF_ERROR(command("P0"));
  return settled("M0, G1, P0", {});
}

Status VarispecProtocol::disarmSync() {
  MVHSI_RETURN_IF_ERROR(command("G0"));
  return settled("G0", {});
}

}  // namespace mvhsi::drivers
