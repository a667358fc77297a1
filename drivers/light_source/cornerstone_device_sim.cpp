// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/cornerstone_device_sim.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>

namespace mvhsi::drivers {
namespace {

constexpr int kOk = -1;  // command(): no error
constexpr int kNotUnderstood = 1;
constexpr int kBadParameter = 2;
constexpr int kDestinationNotAllowed = 3;
constexpr int kNoAccessory = 6;

std::optional<double> number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string upper(std::string s) {
  for (char& c : s) c = char(std::toupper(uint8_t(c)));
  return s;
}

}  // namespace

CornerstoneDeviceSim::CornerstoneDeviceSim(CornerstoneSimConfig config)
    : config_(std::move(config)), wavelength_nm_(config_.start_nm) {}

void CornerstoneDeviceSim::rejectNext(int error_code) {
  std::lock_guard lock(mutex_);
  reject_next_ = error_code;
}

double CornerstoneDeviceSim::wavelengthNm() const {
  std::lock_guard lock(mutex_);
  return wavelength_nm_;
}
bool CornerstoneDeviceSim::shutterOpen() const {
  std::lock_guard lock(mutex_);
  return shutter_open_;
}
bool CornerstoneDeviceSim::handshake() const {
  std::lock_guard lock(mutex_);
  return handshake_;
}
int CornerstoneDeviceSim::grating() const {
  std::lock_guard lock(mutex_);
  return grating_;
}
std::vector<std::string> CornerstoneDeviceSim::commandLog() const {
  std::lock_guard lock(mutex_);
  return log_;
}

void CornerstoneDeviceSim::onBytes(std::string_view bytes, Clock::TimePoint now) {
  for (char c : bytes) {
    if (echo_) emit(std::string(1, c), now);
    if (c == '\r') continue;
    if (c != '\n') {
      line_ += c;
      continue;
    }
    if (!commandArrived()) {
      line_.clear();  // the line went down with this command
      return;
    }
    queue_.push_back({line_, now});
    line_.clear();
  }
  advance(now);
}

void CornerstoneDeviceSim::advance(Clock::TimePoint now) {
  while (!queue_.empty() && busy_until_ <= now) {
    const Pending p = queue_.front();
    queue_.pop_front();
    execute(p.line, std::max(p.arrived, busy_until_));
  }
}

std::optional<Clock::TimePoint> CornerstoneDeviceSim::nextInternalEventAt() const {
  if (!queue_.empty()) return busy_until_;
  return std::nullopt;
}

void CornerstoneDeviceSim::execute(const std::string& raw, Clock::TimePoint t) {
  log_.push_back(raw);
  std::string line = raw;
  while (!line.empty() && std::isspace(uint8_t(line.back()))) line.pop_back();
  const size_t space = line.find(' ');
  const std::string word = upper(line.substr(0, space));
  std::string arg = space == std::string::npos ? "" : line.substr(space + 1);
  while (!arg.empty() && std::isspace(uint8_t(arg.front()))) arg.erase(0, 1);

  int error = kOk;
  Clock::TimePoint done = t;
  if (reject_next_ >= 0) {
    error = reject_next_;
    reject_next_ = -1;
  } else if (!word.empty() && word.back() == '?') {
    if (auto a = query(word))
      answer(*a, t);
    else
      error = kNotUnderstood;
  } else {
    error = command(word, arg, t, done);
  }
  if (error != kOk) {
    error_code_ = error;
    status_byte_ = 0x20;
  }
  if (!handshake_) return;
  // The handshake is the status byte, "20" at once on an error, else "00" once the statement is complete;
  // it is cleared by being reported.
  emit(status_byte_ ? "20\r\n" : "00\r\n", (error != kOk ? t : done) + config_.answer_delay);
  status_byte_ = 0;
}

std::optional<std::string> CornerstoneDeviceSim::query(const std::string& word) {
  if (word == "WAVE?") return fmt::format("{:.3f}", wavelength_nm_);
  if (word == "SHUTTER?") return std::string(shutter_open_ ? "O" : "C");
  if (word == "GRAT?") return fmt::format("{}", grating_);
  if (word == "FILTER?") {
    if (!config_.filter_wheel) return std::nullopt;
    return fmt::format("{}", filter_);
  }
  if (word == "INFO?") return config_.info;
  if (word == "HANDSHAKE?") return std::string(handshake_ ? "1" : "0");
  if (word == "STB?") {
    const std::string s = status_byte_ ? "20" : "00";
    status_byte_ = 0;
    return s;
  }
  if (word == "ERROR?") {
    const std::string s = fmt::format("{}", error_code_);
    error_code_ = 0;
    return s;
  }
  return std::nullopt;
}

int CornerstoneDeviceSim::command(const std::string& word, const std::string& arg, Clock::TimePoint t,
                                  Clock::TimePoint& done) {
  if (word == "HANDSHAKE" || word == "ECHO") {
    const auto v = number(arg);
    if (!v || (*v != 0 && *v != 1)) return kBadParameter;
    (word == "HANDSHAKE" ? handshake_ : echo_) = *v == 1;
    return kOk;
  }
  if (word == "GOWAVE") {
    const auto v = number(arg);
    if (!v) return kBadParameter;
    if (*v < config_.min_nm || *v > config_.max_nm) return kDestinationNotAllowed;
    const auto move = std::chrono::duration_cast<Clock::Duration>(
        std::chrono::duration<double, std::milli>(std::abs(*v - wavelength_nm_) * config_.move_ms_per_nm));
    wavelength_nm_ = *v;
    busy_until_ = done = t + config_.move_base + move;
    return kOk;
  }
  if (word == "SHUTTER") {
    const std::string a = upper(arg);
    if (a != "O" && a != "C") return kBadParameter;
    shutter_open_ = a == "O";
    return kOk;
  }
  if (word == "GRAT") {
    const auto v = number(arg);
    if (!v || *v < 1 || *v > config_.gratings || *v != std::floor(*v)) return kBadParameter;
    if (int(*v) != grating_) busy_until_ = done = t + config_.grating_change;
    grating_ = int(*v);
    return kOk;
  }
  if (word == "FILTER") {
    if (!config_.filter_wheel) return kNoAccessory;
    const auto v = number(arg);
    if (!v || *v < 1 || *v > 6) return kBadParameter;
    filter_ = int(*v);
    return kOk;
  }
  if (word == "ABORT") {
    busy_until_ = std::min(busy_until_, t);
    return kOk;
  }
  return kNotUnderstood;
}

}  // namespace mvhsi::drivers
