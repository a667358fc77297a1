// SPDX-License-Identifier: Apache-2.0
#include "drivers/tunable_filter/kurios_device_sim.h"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <sstream>

namespace mvhsi::drivers {
namespace {

constexpr std::string_view kNotDefined = "CMD_NOT_DEFINED";
// Not in the manual pages at hand: what the simulator answers to an argument it refuses.
constexpr std::string_view kBadArgument = "CMD_ARG_INVALID";

std::optional<double> number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

bool validBandwidth(double v) { return v == 1 || v == 2 || v == 4 || v == 8; }

}  // namespace

KuriosDeviceSim::KuriosDeviceSim(KuriosSimConfig config, Clock::TimePoint power_up)
    : config_(std::move(config)), power_up_(power_up) {}

void KuriosDeviceSim::rejectNext() {
  std::lock_guard lock(mutex_);
  reject_next_ = true;
}

void KuriosDeviceSim::triggerPulse(Clock::TimePoint) {
  std::lock_guard lock(mutex_);
  if (output_mode_ != 3 || sequence_.empty()) return;
  step_ = (step_ + 1) % int(sequence_.size());
  wavelength_nm_ = sequence_[size_t(step_)].nm;
  bandwidth_ = sequence_[size_t(step_)].bandwidth;
}

double KuriosDeviceSim::wavelengthNm() const {
  std::lock_guard lock(mutex_);
  return wavelength_nm_;
}
int KuriosDeviceSim::bandwidth() const {
  std::lock_guard lock(mutex_);
  return bandwidth_;
}
int KuriosDeviceSim::outputMode() const {
  std::lock_guard lock(mutex_);
  return output_mode_;
}
std::vector<double> KuriosDeviceSim::sequence() const {
  std::lock_guard lock(mutex_);
  std::vector<double> out;
  for (const Step& s : sequence_) out.push_back(s.nm);
  return out;
}
std::vector<std::string> KuriosDeviceSim::commandLog() const {
  std::lock_guard lock(mutex_);
  return log_;
}

int KuriosDeviceSim::status(Clock::TimePoint now) const {
  if (now < power_up_ + config_.init_time) return 0;
  if (now < power_up_ + config_.init_time + config_.warmup_time) return 1;
  return 2;
}

void KuriosDeviceSim::onBytes(std::string_view bytes, Clock::TimePoint now) {
  for (char c : bytes) {
    if (c == '\n') continue;
    if (c != '\r') {
      line_ += c;
      continue;
    }
    if (!commandArrived()) {
      line_.clear();  // the line went down with this command
      return;
    }
    const std::string line = line_;
    line_.clear();
    execute(line, now);
  }
}

void KuriosDeviceSim::execute(const std::string& line, Clock::TimePoint now) {
  log_.push_back(line);
  const Clock::TimePoint due = now + config_.answer_delay;
  const size_t eq = line.find('=');
  const bool is_query = !line.empty() && line.back() == '?';
  if (reject_next_ || line.empty() || (eq == std::string::npos && !is_query)) {
    reject_next_ = false;
    emit(fmt::format("{}\r>", kNotDefined), due);
    return;
  }
  if (is_query) {
    std::string keyword = line.substr(0, line.size() - 1);
    for (char& c : keyword) c = char(std::toupper(uint8_t(c)));
    const std::string answer = query(keyword, now);
    emit(answer.empty() ? fmt::format("{}\r>", kNotDefined) : answer + "\r>", due);
    return;
  }
  std::string keyword = line.substr(0, eq);
  for (char& c : keyword) c = char(std::toupper(uint8_t(c)));
  const std::string args = line.substr(eq + 1);
  const bool known = keyword == "WL" || keyword == "BW" || keyword == "OM" || keyword == "SS" ||
                     keyword == "DS" || keyword == "TI";
  if (!known) {
    emit(fmt::format("{}\r>", kNotDefined), due);
    return;
  }
  emit(set(keyword, args) ? std::string(">") : fmt::format("{}\r>", kBadArgument), due);
}

std::string KuriosDeviceSim::query(const std::string& keyword, Clock::TimePoint now) const {
  if (keyword == "*IDN")
    return fmt::format("THORLABS KURIOS-VB1 SN-{} HW1.0 FW{} CN-{}", config_.head_serial, config_.firmware,
                       config_.controller_serial);
  if (keyword == "SP") return fmt::format("WLmax={:.3f}\rWLmin={:.3f}", config_.max_nm, config_.min_nm);
  if (keyword == "OH") return "OH=271";  // visible head with black, wide, medium and narrow (manual)
  if (keyword == "WL") return fmt::format("WL={:.3f}", wavelength_nm_);
  if (keyword == "BW") return fmt::format("BW={}", bandwidth_);
  if (keyword == "OM") return fmt::format("OM={}", output_mode_);
  if (keyword == "ST") return fmt::format("ST={}", status(now));
  if (keyword == "TP") return fmt::format("TP={:.1f}", config_.temperature_c);
  if (keyword == "TI") return fmt::format("TI={}", default_interval_ms_);
  if (keyword == "SS") {
    if (sequence_.empty()) return "SS=0";
    std::string out;
    for (size_t i = 0; i < sequence_.size(); ++i)
      out += fmt::format("{}SS{}={:.3f} {} {}", i ? "\r" : "", i + 1, sequence_[i].nm,
                         sequence_[i].interval_ms, sequence_[i].bandwidth);
    return out;
  }
  return {};
}

bool KuriosDeviceSim::set(const std::string& keyword, const std::string& args) {
  const std::vector<std::string> w = words(args);
  std::vector<double> v;
  for (const std::string& s : w) {
    const auto n = number(s);
    if (!n) return false;
    v.push_back(*n);
  }
  if (v.empty()) return false;
  if (keyword == "WL") {
    if (v.size() != 1 || v[0] < config_.min_nm || v[0] > config_.max_nm) return false;
    wavelength_nm_ = v[0];
    return true;
  }
  if (keyword == "BW") {
    if (v.size() != 1 || !validBandwidth(v[0])) return false;
    bandwidth_ = int(v[0]);
    return true;
  }
  if (keyword == "OM") {
    if (v.size() != 1 || v[0] < 1 || v[0] > 5 || v[0] != std::floor(v[0])) return false;
    output_mode_ = int(v[0]);
    step_ = -1;
    if (output_mode_ == 3 && !sequence_.empty()) {
      // Armed at the first step; each trigger pulse moves on.
      step_ = 0;
      wavelength_nm_ = sequence_[0].nm;
    }
    return true;
  }
  if (keyword == "TI") {
    if (v.size() != 1 || v[0] < 1 || v[0] > 60000) return false;
    default_interval_ms_ = int(v[0]);
    return true;
  }
  if (keyword == "DS") {
    // DS=0 deletes the whole list, DS=n step n (1-based).
    if (v.size() != 1 || v[0] < 0 || v[0] > double(sequence_.size())) return false;
    if (v[0] == 0)
      sequence_.clear();
    else
      sequence_.erase(sequence_.begin() + int(v[0]) - 1);
    return true;
  }
  // SS=index wavelength [interval_ms [bandwidth]]: an index past the end fills with 550 nm, 50 ms, WIDE.
  if (v.size() < 2 || v.size() > 4 || v[0] < 1 || v[0] > 1024 || v[1] < config_.min_nm ||
      v[1] > config_.max_nm)
    return false;
  const int interval = v.size() > 2 ? int(v[2]) : default_interval_ms_;
  const int bw = v.size() > 3 ? int(v[3]) : 2;
  if (interval < 1 || interval > 60000 || !validBandwidth(bw)) return false;
  const size_t index = size_t(v[0]) - 1;
  while (sequence_.size() <= index) sequence_.push_back({550.0, default_interval_ms_, 2});
  sequence_[index] = {v[1], interval, bw};
  return true;
}

}  // namespace mvhsi::drivers
