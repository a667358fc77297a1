// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/kurios_protocol.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <sstream>

namespace mvhsi::drivers {

using Code = absl::StatusCode;
using transport::printable;

namespace {

constexpr auto kQuiet = std::chrono::milliseconds(50);

bool printableAscii(std::string_view s) {
  for (unsigned char c : s)
    if (c < 0x20 || c >= 0x7f) return false;
  return true;
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::toupper(uint8_t(c)));
  return out;
}

// The value of a "KEY=value" line, if the line has that key (case-insensitive).
std::optional<std::string> valueOf(const std::string& line, std::string_view key) {
  const size_t eq = line.find('=');
  if (eq == std::string::npos || upper(line.substr(0, eq)) != upper(key)) return std::nullopt;
  return line.substr(eq + 1);
}

std::optional<double> parseNumber(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

}  // namespace

std::string_view toString(KuriosState state) {
  switch (state) {
    case KuriosState::Initialising:
      return "initialising";
    case KuriosState::WarmingUp:
      return "warming up";
    case KuriosState::Ready:
      return "ready";
  }
  return "?";
}

KuriosProtocol::KuriosProtocol(transport::SerialLink& link, Clock& clock, std::string who,
                               KuriosTiming timing)
    : link_(link), clock_(clock), who_(std::move(who)), timing_(timing) {}

StatusOr<std::vector<std::string>> KuriosProtocol::exchangeOnce(std::string_view statement, bool& garbled) {
  garbled = false;
  MVHSI_RETURN_IF_ERROR(annotate(link_.write(fmt::format("{}\r", statement)), who_));
  auto raw = link_.readUntil(">", timing_.answer_timeout);
  if (!raw.ok()) {
    if (raw.status().code() == Code::kDeadlineExceeded && link_.buffered().empty())
      return Status(Code::kUnavailable,
                    fmt::format("{}: no answer to '{}' ({}): is the controller on, and set to 115200 baud?",
                                who_, printable(statement), messageOf(raw.status())));
    if (raw.status().code() != Code::kDeadlineExceeded && raw.status().code() != Code::kDataLoss)
      return annotate(raw.status(), who_);
    garbled = true;
    return annotate(raw.status(), who_);
  }
  std::vector<std::string> lines;
  std::string cur;
  for (char c : *raw + "\r") {
    if (c != '\r' && c != '\n') {
      cur += c;
      continue;
    }
    if (!cur.empty()) lines.push_back(cur);
    cur.clear();
  }
  // The manual shows no echo; should a unit echo anyway, its echo is not an answer.
  if (!lines.empty() && lines.front() == statement) lines.erase(lines.begin());
  for (const std::string& line : lines) {
    if (!printableAscii(line)) {
      garbled = true;
      return Status(Code::kDataLoss, fmt::format("{}: garbled answer to '{}': '{}'", who_,
                                                 printable(statement), printable(line)));
    }
    if (line.rfind("CMD_NOT_DEFINED", 0) == 0)
      return Status(Code::kInternal,
                    fmt::format("{}: the controller does not know '{}' (CMD_NOT_DEFINED): does its firmware "
                                "differ from the manual's (rev G)?",
                                who_, printable(statement)));
    if (line.rfind("CMD_", 0) == 0)
      return Status(Code::kInvalidArgument,
                    fmt::format("{}: the controller refused '{}' ({})", who_, printable(statement), line));
  }
  return lines;
}

StatusOr<std::vector<std::string>> KuriosProtocol::exchange(std::string_view statement) {
  bool garbled = false;
  auto lines = exchangeOnce(statement, garbled);
  if (!garbled) return lines;
  ++link_.stats().garbled;
  ++link_.stats().recoveries;
  MVHSI_RETURN_IF_ERROR(annotate(link_.clearInput(kQuiet), who_));
  lines = exchangeOnce(statement, garbled);
  if (garbled) {
    ++link_.stats().garbled;
    return Status(Code::kDataLoss,
                  fmt::format("{} (twice: check the cable and the baud rate)", messageOf(lines.status())));
  }
  return lines;
}

StatusOr<std::string> KuriosProtocol::get(std::string_view keyword) {
  const std::string query = fmt::format("{}?", keyword);
  for (int attempt = 0; attempt < 2; ++attempt) {
    MVHSI_ASSIGN_OR_RETURN(std::vector<std::string> lines, exchange(query));
    for (const std::string& line : lines)
      if (auto v = valueOf(line, keyword)) return *v;
    ++link_.stats().garbled;
    if (attempt == 0) {
      ++link_.stats().recoveries;
      MVHSI_RETURN_IF_ERROR(annotate(link_.clearInput(kQuiet), who_));
      continue;
    }
    return Status(Code::kDataLoss, fmt::format("{}: no '{}=' in the answer to '{}': '{}'", who_, keyword,
                                               query, printable(fmt::format("{}", fmt::join(lines, "|")))));
  }
  return Status(Code::kInternal, "unreachable");
}

Status KuriosProtocol::set(std::string_view keyword, std::string_view value) {
  const std::string statement = fmt::format("{}={}", keyword, value);
  MVHSI_ASSIGN_OR_RETURN(std::vector<std::string> lines, exchange(statement));
  if (!lines.empty())
    return Status(Code::kDataLoss, fmt::format("{}: unexpected answer to '{}': '{}'", who_, statement,
                                               printable(lines.front())));
  return OkStatus();
}

StatusOr<double> KuriosProtocol::number(std::string_view keyword) {
  MVHSI_ASSIGN_OR_RETURN(std::string v, get(keyword));
  const auto n = parseNumber(v);
  if (!n)
    return Status(Code::kDataLoss,
                  fmt::format("{}: '{}?' answered '{}', not a number", who_, keyword, printable(v)));
  return *n;
}

Status KuriosProtocol::flush() {
  MVHSI_RETURN_IF_ERROR(annotate(link_.write("\r"), who_));
  auto answer = link_.readUntil(">", timing_.answer_timeout);
  if (!answer.ok() && answer.status().code() == Code::kDeadlineExceeded && link_.buffered().empty())
    return Status(Code::kUnavailable,
                  fmt::format("{}: no prompt after CR ({}): is the controller on, and set to 115200 baud?",
                              who_, messageOf(answer.status())));
  if (!answer.ok() && answer.status().code() == Code::kUnavailable) return annotate(answer.status(), who_);
  return annotate(link_.clearInput(kQuiet), who_);
}

StatusOr<KuriosIdentity> KuriosProtocol::identify() {
  MVHSI_ASSIGN_OR_RETURN(std::vector<std::string> lines, exchange("*idn?"));
  if (lines.empty()) return Status(Code::kDataLoss, fmt::format("{}: empty answer to '*idn?'", who_));
  KuriosIdentity id{.text = lines.front()};
  std::istringstream in(id.text);
  std::string word;
  for (int i = 0; in >> word; ++i) {
    if (i == 1) id.model = word;
    if (word.rfind("SN-", 0) == 0) id.head_serial = word.substr(3);
    if (word.rfind("FW", 0) == 0) id.firmware = word.substr(2);
  }
  if (upper(id.text).rfind("THORLABS", 0) != 0)
    return Status(Code::kFailedPrecondition,
                  fmt::format("{}: '*idn?' answered '{}': not a Thorlabs Kurios controller (check `port`)",
                              who_, printable(id.text)));
  return id;
}

StatusOr<std::pair<double, double>> KuriosProtocol::range() {
  MVHSI_ASSIGN_OR_RETURN(std::vector<std::string> lines, exchange("SP?"));
  std::optional<double> lo, hi;
  for (const std::string& line : lines) {
    if (auto v = valueOf(line, "WLmin")) lo = parseNumber(*v);
    if (auto v = valueOf(line, "WLmax")) hi = parseNumber(*v);
  }
  if (!lo || !hi || !(*hi > *lo))
    return Status(Code::kDataLoss, fmt::format("{}: unexpected answer to 'SP?': '{}'", who_,
                                               printable(fmt::format("{}", fmt::join(lines, "|")))));
  return std::make_pair(*lo, *hi);
}

StatusOr<KuriosState> KuriosProtocol::state() {
  MVHSI_ASSIGN_OR_RETURN(double v, number("ST"));
  if (v == 0) return KuriosState::Initialising;
  if (v == 1) return KuriosState::WarmingUp;
  if (v == 2) return KuriosState::Ready;
  return Status(Code::kDataLoss, fmt::format("{}: unknown status ST={}", who_, v));
}

Status KuriosProtocol::waitReady(const std::function<void(KuriosState)>& progress, std::stop_token cancel) {
  const Clock::TimePoint deadline = clock_.now() + timing_.ready_timeout;
  std::optional<KuriosState> last;
  for (;;) {
    MVHSI_ASSIGN_OR_RETURN(KuriosState s, state());
    if (progress && s != last) progress(s);
    last = s;
    if (s == KuriosState::Ready) return OkStatus();
    const Clock::TimePoint now = clock_.now();
    if (now >= deadline)
      return Status(Code::kDeadlineExceeded,
                    fmt::format("{}: still {} after {:.0f} s (ready_timeout_s)", who_, toString(s),
                                std::chrono::duration<double>(timing_.ready_timeout).count()));
    if (!clock_.sleepUntil(std::min(deadline, now + timing_.status_poll), cancel) || cancel.stop_requested())
      return Status(Code::kAborted, fmt::format("{}: cancelled while {}", who_, toString(s)));
  }
}

StatusOr<double> KuriosProtocol::temperature() { return number("TP"); }
StatusOr<double> KuriosProtocol::wavelength() { return number("WL"); }

Status KuriosProtocol::tune(double nm) { return set("WL", fmt::format("{:.3f}", nm)); }

Status KuriosProtocol::setBandwidth(KuriosBandwidth bandwidth) {
  return set("BW", fmt::format("{}", int(bandwidth)));
}

Status KuriosProtocol::setOutputMode(KuriosOutputMode mode) {
  return set("OM", fmt::format("{}", int(mode)));
}

Status KuriosProtocol::loadSequence(const std::vector<double>& wavelengths_nm, int interval_ms,
                                    KuriosBandwidth bandwidth) {
  MVHSI_RETURN_IF_ERROR(set("DS", "0"));
  for (size_t i = 0; i < wavelengths_nm.size(); ++i)
    MVHSI_RETURN_IF_ERROR(
        set("SS", fmt::format("{} {:.3f} {} {}", i + 1, wavelengths_nm[i], interval_ms, int(bandwidth))));
  return OkStatus();
}

}  // namespace mvhsi::drivers
