// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/varispec_device_sim.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <optional>

namespace mvhsi::drivers {
namespace {

constexpr char kEsc = 0x1b;
// Manual table 4.
enum Error {
  kSyntax = 1,
  kReadOnly = 2,
  kBadExercise = 3,
  kNotInitialised = 4,
  kBadInitialise = 5,
  kBadMode = 7,
  kNoPalette = 9,
  kElementOutOfRange = 11,
  kWavelengthOutOfRange = 12,
  kBadGo = 17,
};

std::optional<double> number(std::string_view text) {
  const std::string s(text);
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<int> integer(std::string_view text, int lo, int hi) {
  const auto v = number(text);
  if (!v || *v != std::floor(*v) || *v < lo || *v > hi) return std::nullopt;
  return int(*v);
}

std::string trim(std::string_view s) {
  while (!s.empty() && std::isspace(uint8_t(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(uint8_t(s.back()))) s.remove_suffix(1);
  return std::string(s);
}

// "550.000,0", "550 1", "460" → the numbers, separated by a comma or white space (the manual's <sep>).
std::vector<std::string> fields(const std::string& arg) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : arg) {
    if (c == ',' || std::isspace(uint8_t(c))) {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

}  // namespace

VarispecDeviceSim::VarispecDeviceSim(VarispecSimConfig config)
    : config_(std::move(config)),
      initialised_(config_.initialised),
      exercised_(config_.exercised),
      wavelength_nm_(config_.start_nm) {}

void VarispecDeviceSim::rejectNext(int error_code) {
  std::lock_guard lock(mutex_);
  reject_next_ = error_code;
}

void VarispecDeviceSim::busyUntil(Clock::TimePoint until) {
  std::lock_guard lock(mutex_);
  busy_until_ = std::max(busy_until_, until);
}

void VarispecDeviceSim::syncPulse(Clock::TimePoint now) {
  std::lock_guard lock(mutex_);
  advance(now);
  pulse(now);
}

void VarispecDeviceSim::pulse(Clock::TimePoint now) {
  if (go_ == 0 || ++pulses_ < go_) return;
  pulses_ = 0;
  if (mode_ == 0 && !palette_.empty()) {
    element_ = element_ == 255 ? 0 : (element_ + 1) % int(palette_.size());
    tuneTo(palette_[size_t(element_)], now);
  } else if (mode_ == 4) {
    tuneTo(wavelength_nm_ + jump_nm_, now);
  }
}

double VarispecDeviceSim::wavelengthNm() const {
  std::lock_guard lock(mutex_);
  return wavelength_nm_;
}
int VarispecDeviceSim::paletteElement() const {
  std::lock_guard lock(mutex_);
  return element_;
}
std::vector<double> VarispecDeviceSim::palette() const {
  std::lock_guard lock(mutex_);
  return palette_;
}
int VarispecDeviceSim::errorCode() const {
  std::lock_guard lock(mutex_);
  return error_code_;
}
int VarispecDeviceSim::syncEnabled() const {
  std::lock_guard lock(mutex_);
  return go_;
}
int VarispecDeviceSim::initialisations() const {
  std::lock_guard lock(mutex_);
  return initialisations_;
}
int VarispecDeviceSim::exercises() const {
  std::lock_guard lock(mutex_);
  return exercises_;
}
std::vector<std::string> VarispecDeviceSim::commandLog() const {
  std::lock_guard lock(mutex_);
  return log_;
}

char VarispecDeviceSim::statusCharacter() const {
  int s = 0x40;
  if (initialised_) s |= 0x01;
  if (exercised_) s |= 0x02;
  if (!palette_.empty()) s |= 0x04;
  if (brief_ != 0) s |= 0x08;
  if (error_code_ != 0) s |= 0x20;
  return char(s);
}

void VarispecDeviceSim::onBytes(std::string_view bytes, Clock::TimePoint now) {
  for (char c : bytes) {
    emit(std::string(1, c), now);  // the echo
    switch (c) {
      case '@':
        emit(std::string(1, statusCharacter()), now);
        break;
      case '!':
        emit(busyAt(now) ? "<" : ">", now);
        break;
      case kEsc:
        // Stops what is running and empties the queue; idle again within 20 ms (manual).
        line_.clear();
        queue_.clear();
        operation_ = Operation::None;
        busy_until_ = now + std::chrono::milliseconds(20);
        break;
      case '\r':
        if (!commandArrived()) {
          line_.clear();  // the line went down with this command
          return;
        }
        queue_.push_back({line_, now});
        line_.clear();
        break;
      case '\n':
        break;
      default:
        line_ += c;
    }
  }
  advance(now);
}

void VarispecDeviceSim::finishOperation(Clock::TimePoint now) {
  if (operation_ == Operation::None || busy_until_ > now) return;
  if (operation_ == Operation::Initialise) {
    initialised_ = true;
    ++initialisations_;
  }
  if (operation_ == Operation::Exercise) {
    exercised_ = true;
    exercises_ += exercise_cycles_;
  }
  operation_ = Operation::None;
}

void VarispecDeviceSim::advance(Clock::TimePoint now) {
  finishOperation(now);
  while (!queue_.empty() && busy_until_ <= now) {
    const Pending p = queue_.front();
    queue_.pop_front();
    const Clock::TimePoint t = std::max(p.arrived, busy_until_);
    finishOperation(t);
    execute(p.line, t);
    finishOperation(now);
  }
}

std::optional<Clock::TimePoint> VarispecDeviceSim::nextInternalEventAt() const {
  if (!queue_.empty()) return busy_until_;
  return std::nullopt;
}

void VarispecDeviceSim::reply(const std::string& letter_and_value, Clock::TimePoint t) {
  std::string line = letter_and_value;
  if (brief_ == 1) {
    line = trim(line.substr(1));  // brief: no letter, no leading spaces
  }
  emit(line + "\r", t + config_.answer_delay);
}

void VarispecDeviceSim::execute(const std::string& raw, Clock::TimePoint t) {
  log_.push_back(raw);
  const std::string line = trim(raw);
  if (reject_next_ != 0) {
    fail(reject_next_);
    reject_next_ = 0;
    return;
  }
  if (line.empty() || !std::isalpha(uint8_t(line[0]))) return fail(kSyntax);
  const char letter = char(std::toupper(uint8_t(line[0])));
  const std::string arg = trim(line.substr(1));
  if (arg == "?") return executeQuery(letter, t);
  executeCommand(letter, arg, t);
}

void VarispecDeviceSim::executeQuery(char letter, Clock::TimePoint t) {
  switch (letter) {
    case 'B':
      return reply(fmt::format("B{:>6}", brief_), t);
    case 'C':
      return reply(fmt::format("C{:>6}", 0), t);
    case 'D':
      reply(fmt::format("D{:>6}", palette_.size()), t);
      for (double nm : palette_) reply(fmt::format("D{:>8.2f}", nm), t);
      return;
    case 'E':
      return reply(fmt::format("E{:>6}", operation_ == Operation::Exercise ? exercise_cycles_ : 0), t);
    case 'G':
      return reply(fmt::format("G{:>6}", go_), t);
    case 'I':
      return reply(fmt::format("I{:>6}", initialised_ ? 1 : 0), t);
    case 'J':
      return reply(fmt::format("J{:>8.2f}", jump_nm_), t);
    case 'M':
      return reply(fmt::format("M{:>6}", mode_), t);
    case 'P':
      return reply(fmt::format("P{:>6}", element_), t);
    case 'R':
      return reply(fmt::format("R{:>6}", error_code_), t);
    case 'V':
      // Manual: "v___rrr__bbbb.bb__tttt.tt_sssss" (an underscore is one space).
      return reply(fmt::format("V   {}  {:.2f}  {:.2f} {}", config_.firmware, config_.min_nm, config_.max_nm,
                               config_.serial),
                   t);
    case 'W':
      if (!initialised_) return reply("W*", t);
      return reply(fmt::format("W{:>8.2f}", wavelength_nm_), t);
    case 'X':
      return reply(fmt::format("X{:>6}", 0), t);
    case 'Y':
      return reply(fmt::format("Y{:>8.2f}", config_.temperature_c), t);
    default:
      return fail(kSyntax);
  }
}

void VarispecDeviceSim::tuneTo(double nm, Clock::TimePoint t) {
  if (!initialised_) return fail(kNotInitialised);
  if (!(nm >= config_.min_nm && nm <= config_.max_nm)) return fail(kWavelengthOutOfRange);
  wavelength_nm_ = nm;
  busy_until_ = std::max(busy_until_, t + config_.tune_time);
  if (operation_ == Operation::None) operation_ = Operation::Tune;
}

void VarispecDeviceSim::executeCommand(char letter, const std::string& arg, Clock::TimePoint t) {
  switch (letter) {
    case 'B': {
      const auto v = integer(arg, 0, 2);
      if (!v) return fail(kSyntax);
      brief_ = *v;
      return;
    }
    case 'C': {
      const auto v = integer(arg, 0, 1);
      if (!v) return fail(kSyntax);
      if (*v) {
        palette_.clear();
        element_ = 255;
      }
      return;
    }
    case 'D': {
      const auto f = fields(arg);
      const auto nm = f.empty() ? std::nullopt : number(f[0]);
      if (!nm || f.size() > 2) return fail(kSyntax);
      if (!initialised_) return fail(kNotInitialised);
      if (!(*nm >= config_.min_nm && *nm <= config_.max_nm)) return fail(kWavelengthOutOfRange);
      if (f.size() == 1) return palette_.push_back(*nm);
      // Elements are defined in sequence: an index just past the end appends, further ones are a fault.
      const auto index = integer(f[1], 0, 127);
      if (!index || *index > int(palette_.size())) return fail(kElementOutOfRange);
      if (*index == int(palette_.size())) return palette_.push_back(*nm);
      palette_[size_t(*index)] = *nm;
      return;
    }
    case 'E': {
      const auto v = integer(arg, 0, 255);
      if (!v) return fail(kBadExercise);
      if (*v == 0) return;
      exercise_cycles_ = *v;
      operation_ = Operation::Exercise;
      busy_until_ = t + config_.exercise_time * *v;
      return;
    }
    case 'G': {
      const auto v = integer(arg, 0, 255);
      if (!v) return fail(kBadGo);
      go_ = *v;
      pulses_ = 0;
      return;
    }
    case 'I': {
      const auto v = integer(arg, 0, 1);
      if (!v) return fail(kBadInitialise);
      if (*v == 0) return;  // temperature re-correction, a millisecond or two
      initialised_ = false;
      operation_ = Operation::Initialise;
      busy_until_ = t + config_.init_time;
      return;
    }
    case 'J': {
      const auto v = number(arg);
      if (!v) return fail(kSyntax);
      jump_nm_ = *v;
      return;
    }
    case 'M': {
      const auto v = integer(arg, 0, 4);
      if (!v || (*v != 0 && *v != 4)) return fail(kBadMode);
      mode_ = *v;
      return;
    }
    case 'P': {
      if (palette_.empty()) return fail(kNoPalette);
      int index;
      if (arg == ">" || arg == "<") {
        const int n = int(palette_.size());
        index = element_ == 255 ? 0 : (element_ + (arg == ">" ? 1 : n - 1)) % n;
      } else {
        const auto v = integer(arg, 0, 127);
        if (!v || *v >= int(palette_.size())) return fail(kElementOutOfRange);
        index = *v;
      }
      element_ = index;
      return tuneTo(palette_[size_t(index)], t);
    }
    case 'R': {
      const auto v = integer(arg, 0, 1);
      if (!v) return fail(kSyntax);
      if (*v) error_code_ = 0;
      return;
    }
    case 'W': {
      if (arg == ">" || arg == "<") return tuneTo(wavelength_nm_ + (arg == ">" ? jump_nm_ : -jump_nm_), t);
      const auto v = number(arg);
      if (!v) return fail(kSyntax);
      return tuneTo(*v, t);
    }
    case 'X': {
      const auto v = integer(arg, 0, 255);
      if (!v) return fail(kSyntax);
      if (*v != 0) pulse(t);
      return;
    }
    case 'V':
    case 'Y':
      return fail(kReadOnly);
    default:
      return fail(kSyntax);
  }
}

}  // namespace mvhsi::drivers
