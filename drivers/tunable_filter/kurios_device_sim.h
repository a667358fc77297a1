// SPDX-License-Identifier: Apache-2.0
// A Thorlabs KURIOS-VB1 LCTF controller on its command line, as the user manual (rev G, 2019, §5.3–5.4)
// describes it: "Keyword=argument" / "Keyword?" lines ending in CR, answers as "Keyword=value" lines, the
// prompt '>' after each accepted command, CMD_NOT_DEFINED (then '>') for a command it does not know, no
// echo. Status ST goes 0 (initialising) → 1 (warming up) → 2 (ready) after power-up. Sequences (SS=, DS=,
// OM=3) step on an external trigger pulse. Where the manual pages at hand are silent (the reply to a bad
// argument, the temperature format) the choices are listed in docs/drivers/kurios.md.
#pragma once

#include <string>
#include <vector>

#include "drivers/transport/serial_device_sim.h"

namespace mvhsi::drivers {

struct KuriosSimConfig {
  double min_nm = 420.0;  // VIS head (SP? in the manual)
  double max_nm = 730.0;
  std::string head_serial = "M00412345";
  std::string controller_serial = "M00454321";
  std::string firmware = "1.2";
  Clock::Duration init_time = std::chrono::seconds(2);
  Clock::Duration warmup_time = std::chrono::seconds(10);
  Clock::Duration answer_delay = std::chrono::milliseconds(2);
  double temperature_c = 37.0;
};

class KuriosDeviceSim final : public transport::SerialDeviceSim {
 public:
  // `power_up`: when the controller was switched on (ST counts from there).
  KuriosDeviceSim(KuriosSimConfig config, Clock::TimePoint power_up);

  // The next command is answered CMD_NOT_DEFINED instead of being carried out.
  void rejectNext();
  // A pulse on the external trigger input (OM=3: next sequence step).
  void triggerPulse(Clock::TimePoint now);

  double wavelengthNm() const;
  int bandwidth() const;
  int outputMode() const;
  std::vector<double> sequence() const;  // the sequence's wavelengths, step 1 first
  std::vector<std::string> commandLog() const;

 protected:
  void onBytes(std::string_view bytes, Clock::TimePoint now) override;
  void advance(Clock::TimePoint) override {}
  std::optional<Clock::TimePoint> nextInternalEventAt() const override { return std::nullopt; }

 private:
  struct Step {
    double nm;
    int interval_ms;
    int bandwidth;
  };
  void execute(const std::string& line, Clock::TimePoint now);
  std::string query(const std::string& keyword, Clock::TimePoint now) const;
  bool set(const std::string& keyword, const std::string& args);
  int status(Clock::TimePoint now) const;

  KuriosSimConfig config_;
  Clock::TimePoint power_up_;
  std::string line_;
  double wavelength_nm_ = 550.0;
  int bandwidth_ = 2;  // WIDE
  int output_mode_ = 1;
  int default_interval_ms_ = 50;
  std::vector<Step> sequence_;
  int step_ = -1;
  bool reject_next_ = false;
  std::vector<std::string> log_;
};

}  // namespace mvhsi::drivers
