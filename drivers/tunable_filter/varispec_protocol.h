// SPDX-License-Identifier: Apache-2.0
// The VariSpec controller's serial protocol, as the CRi user manual (rev 1.37) and Micro-Manager's
// VarispecLCTF adapter speak it: CR-terminated commands, every character echoed (the echo is checked, as
// Micro-Manager does), query answers on the next line, the immediate characters '@' (status), '!' (busy)
// and ESC (clear a garbled buffer). After a garbled answer the buffer is cleared with ESC and the command
// is sent once more; a second garbled answer is DataLoss. Silence (not one byte back) is Unavailable: the
// controller is off or the line is wrong. Errors start with `who` ("lctf (varispec)").
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "drivers/transport/serial_link.h"

namespace mvhsi::drivers {

struct VarispecTiming {
  std::chrono::nanoseconds answer_timeout = std::chrono::milliseconds(600);  // Micro-Manager's value
  std::chrono::nanoseconds init_poll = std::chrono::milliseconds(500);       // '!' during I1 / E1 (MM)
  std::chrono::nanoseconds busy_poll = std::chrono::milliseconds(5);         // '!' while a tune settles
  std::chrono::nanoseconds init_timeout = std::chrono::seconds(120);         // I1 ≈ 30 s + E1 ≈ 12 s
  std::chrono::nanoseconds command_timeout = std::chrono::seconds(2);        // queued commands carried out
};

struct VarispecVersion {
  std::string firmware;
  double min_nm = 0;
  double max_nm = 0;
  std::string serial;
};

// Status character bits (manual table 2; bit 1 is the least significant).
struct VarispecStatus {
  static constexpr uint8_t kInitialised = 0x01;
  static constexpr uint8_t kExercised = 0x02;
  static constexpr uint8_t kPalette = 0x04;
  static constexpr uint8_t kBrief = 0x08;
  static constexpr uint8_t kError = 0x20;
  uint8_t bits = 0;
  bool initialised() const { return bits & kInitialised; }
  bool exercised() const { return bits & kExercised; }
  bool error() const { return bits & kError; }
};

enum class VarispecInitPhase { Initialising, Exercising, Ready };

class VarispecProtocol {
 public:
  VarispecProtocol(transport::SerialLink& link, Clock& clock, std::string who, VarispecTiming timing);

  // ESC, the controller's ≤ 20 ms latency, then drop what arrived: a clean start for the next command.
  Status clearBuffer();
  // Sends `command` + CR and checks the echo.
  Status command(std::string_view command);
  // command(), then the answer line.
  StatusOr<std::string> query(std::string_view command);
  StatusOr<VarispecStatus> status();
  StatusOr<bool> busy();
  // If the status shows an error: reads it (R?), clears it (R1) and returns it as a Status naming `after`.
  Status checkError(std::string_view after);

  // B0 (normal answers), G0 (sync input off), then I1 / E1 as the status asks, polling '!' until idle.
  // `progress` hears each phase. DeadlineExceeded after init_timeout, Aborted on `cancel`.
  Status initialise(const std::function<void(VarispecInitPhase)>& progress, std::stop_token cancel);
  StatusOr<VarispecVersion> version();
  // The wavelength the controller reports; nullopt for "W*" (not initialised or not tunable).
  StatusOr<std::optional<double>> wavelength();
  // W nnn.nnn, then the error check. Returns while the filter may still be busy tuning.
  Status tune(double nm);
  // Waits until the controller has carried out every queued command ('!' answers '>'), then checks the
  // error status: a command's error shows only once it has run.
  Status settled(std::string_view after, std::stop_token cancel);
  // Polls '!' until idle: DeadlineExceeded at `deadline`, Aborted on `cancel`.
  Status waitIdle(Clock::TimePoint deadline, std::chrono::nanoseconds poll, std::stop_token cancel,
                  std::string_view what);

  // Palette for TTL-stepped sweeps: C1, D<wl>,<i> …; arm: M0 (step on sync), G1 (every pulse), P0 (first).
  Status loadPalette(const std::vector<double>& wavelengths_nm);
  Status armPaletteSync();
  Status disarmSync();

 private:
  Status recover();                         // clearBuffer() after a garbled answer, counted
  StatusOr<std::string> immediate(char c);  // '@' / '!': the echo plus one answer character
  Status errorFromCode(int code, std::string_view after) const;
  Status garbled(std::string_view sent, std::string_view got) const;
  Status noAnswer(std::string_view sent, const Status& why) const;

  transport::SerialLink& link_;
  Clock& clock_;
  std::string who_;
  VarispecTiming timing_;
};

// The numbers of an answer line after its letter ("W  550.00" → {550}; "V 201 400.00 720.00 50527" →
// {201, 400, 720, 50527}); the letter may be either case, or absent (brief format).
std::vector<double> varispecAnswerNumbers(std::string_view line);

}  // namespace mvhsi::drivers
