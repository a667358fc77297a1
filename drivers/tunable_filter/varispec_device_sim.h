// SPDX-License-Identifier: Apache-2.0
// A CRi VariSpec LCTF controller as its user manual (MD15474 rev 1.37, "Controlling VariSpec Filters with
// Direct Serial Commands") describes it, for tests and for trying mvhsid without the filter:
//  - every received character is echoed; lines end with CR; query answers are "<letter> <value>" lines in the
//    normal format (B0), the bare value in the brief format (B1);
//  - '@', '!' and ESC act at once: '@' answers the status character (0x40 | initialised 0x01 | exercised
//    0x02 | palette 0x04 | brief 0x08 | error 0x20), '!' answers '<' (busy) or '>' (idle), ESC drops the
//    input queue and aborts what is running;
//  - commands queue while the filter is busy (I1 ≈ 30 s, E1 ≈ 12 s per cycle, a tune ≈ 50 ms);
//  - a bad command records an error code (R? reads it, R1 clears it) and lights the error bit.
// Where the manual is silent the choices are noted in docs/drivers/varispec.md ("W*" before initialisation,
// the uppercase answer letter).
#pragma once

#include <string>
#include <vector>

#include "drivers/transport/serial_device_sim.h"

namespace mvhsi::drivers {

struct VarispecSimConfig {
  double min_nm = 400.0;  // VIS model
  double max_nm = 720.0;
  std::string serial = "50527";
  std::string firmware = "201";
  bool initialised = true;  // as after the automatic power-up sequence; false: the host must send I1 and E1
  bool exercised = true;
  Clock::Duration init_time = std::chrono::seconds(30);
  Clock::Duration exercise_time = std::chrono::seconds(12);  // per E cycle
  Clock::Duration tune_time = std::chrono::milliseconds(50);
  Clock::Duration answer_delay = std::chrono::milliseconds(1);
  double start_nm = 550.0;
  double temperature_c = 24.5;
};

class VarispecDeviceSim final : public transport::SerialDeviceSim {
 public:
  explicit VarispecDeviceSim(VarispecSimConfig config = {});

  // The next line command fails with `error_code` (manual table 4) instead of being carried out.
  void rejectNext(int error_code);
  // The filter is busy (an extended operation) until `until`: commands queue, '!' answers '<'.
  void busyUntil(Clock::TimePoint until);
  // A falling edge on the TTL Sync input (BNC on the rear panel).
  void syncPulse(Clock::TimePoint now);

  double wavelengthNm() const;
  int paletteElement() const;  // 255 when none is selected
  std::vector<double> palette() const;
  int errorCode() const;
  int syncEnabled() const;  // G value
  int initialisations() const;
  int exercises() const;
  std::vector<std::string> commandLog() const;  // complete line commands, in order

 protected:
  void onBytes(std::string_view bytes, Clock::TimePoint now) override;
  void advance(Clock::TimePoint now) override;
  std::optional<Clock::TimePoint> nextInternalEventAt() const override;

 private:
  struct Pending {
    std::string line;
    Clock::TimePoint arrived;
  };
  enum class Operation { None, Initialise, Exercise, Tune };

  void execute(const std::string& line, Clock::TimePoint t);
  void executeQuery(char letter, Clock::TimePoint t);
  void executeCommand(char letter, const std::string& arg, Clock::TimePoint t);
  void tuneTo(double nm, Clock::TimePoint t);
  void pulse(Clock::TimePoint now);  // one sync pulse (mutex_ held)
  void finishOperation(Clock::TimePoint now);
  void reply(const std::string& letter_and_value, Clock::TimePoint t);
  void fail(int code) { error_code_ = code; }
  bool busyAt(Clock::TimePoint now) const { return busy_until_ > now || !queue_.empty(); }
  char statusCharacter() const;

  VarispecSimConfig config_;
  std::string line_;
  std::deque<Pending> queue_;
  Clock::TimePoint busy_until_{};
  Operation operation_ = Operation::None;
  int exercise_cycles_ = 0;
  bool initialised_;
  bool exercised_;
  int brief_ = 0;
  int go_ = 1;  // G: sync service, pulses per step (1 at power-up)
  int mode_ = 0;
  int pulses_ = 0;
  double jump_nm_ = 5.0;
  double wavelength_nm_;
  std::vector<double> palette_;
  int element_ = 255;
  int error_code_ = 0;
  int reject_next_ = 0;
  int initialisations_ = 0;
  int exercises_ = 0;
  std::vector<std::string> log_;
};

}  // namespace mvhsi::drivers
