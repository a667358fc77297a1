// SPDX-License-Identifier: Apache-2.0
// A Newport/Oriel Cornerstone 130/260 monochromator on RS-232, as its manuals (MCS260 §16, CS260B / CS130B
// §15) describe the low-level commands: statements end with LF (CR LF accepted), every received character is
// echoed (ECHO 0 turns that off on the B models), answers end with CR LF. In handshake mode (HANDSHAKE 1)
// the status byte follows every statement: "00" once it is complete (a GOWAVE when the grating has arrived),
// "20" at once on an error, whose code ERROR? then reads (and clears). Statements queue while a move runs.
#pragma once

#include <deque>
#include <string>
#include <vector>

#include "drivers/transport/serial_device_sim.h"

namespace mvhsi::drivers {

struct CornerstoneSimConfig {
  std::string info = "Cornerstone 260 (simulated) v1.0";
  double min_nm = 0.0;  // GOWAVE destinations the grating allows (error 3 outside)
  double max_nm = 1600.0;
  int gratings = 2;
  bool filter_wheel = false;  // FILTER without one is error 6
  Clock::Duration move_base = std::chrono::milliseconds(150);
  double move_ms_per_nm = 1.0;
  Clock::Duration grating_change = std::chrono::seconds(10);
  Clock::Duration answer_delay = std::chrono::milliseconds(2);
  double start_nm = 500.0;
};

class CornerstoneDeviceSim final : public transport::SerialDeviceSim {
 public:
  explicit CornerstoneDeviceSim(CornerstoneSimConfig config = {});

  // The next statement fails with `error_code` (1 not understood, 2 bad parameter, 3 destination not
  // allowed, 6 accessory absent, 7 already there, 8 cannot home, 9 label too long, 0 system error).
  void rejectNext(int error_code);

  double wavelengthNm() const;
  bool shutterOpen() const;
  bool handshake() const;
  int grating() const;
  std::vector<std::string> commandLog() const;

 protected:
  void onBytes(std::string_view bytes, Clock::TimePoint now) override;
  void advance(Clock::TimePoint now) override;
  std::optional<Clock::TimePoint> nextInternalEventAt() const override;

 private:
  struct Pending {
    std::string line;
    Clock::TimePoint arrived;
  };
  // Carries a statement out at `t`: the answer (queries), whether it failed, when it is complete.
  void execute(const std::string& line, Clock::TimePoint t);
  std::optional<std::string> query(const std::string& word);
  int command(const std::string& word, const std::string& arg, Clock::TimePoint t, Clock::TimePoint& done);
  void answer(const std::string& text, Clock::TimePoint t) { emit(text + "\r\n", t + config_.answer_delay); }

  CornerstoneSimConfig config_;
  std::string line_;
  std::deque<Pending> queue_;
  Clock::TimePoint busy_until_{};
  bool echo_ = true;
  bool handshake_ = false;
  double wavelength_nm_;
  bool shutter_open_ = false;
  int grating_ = 1;
  int filter_ = 1;
  int status_byte_ = 0;
  int error_code_ = 0;
  int reject_next_ = -1;
  std::vector<std::string> log_;
};

}  // namespace mvhsi::drivers
