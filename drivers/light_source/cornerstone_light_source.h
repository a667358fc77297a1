// SPDX-License-Identifier: Apache-2.0
// LightSource backend for a Newport/Oriel Cornerstone 130/260 monochromator with its lamp: the tunable
// source of the paper's OL490 mode, one band at a time. RS-232 at 9600 8N1 through CornerstoneProtocol in
// handshake mode. setBand() starts the grating move (GOWAVE) and returns once it is accepted, so the caller
// can overlap it with a camera read-out; waitSettled() waits for the move's completion status (bounded by
// move_timeout_s and by its own timeout, cancellable). The shutter is the output (SHUTTER O|C), closed at
// open() and at close(). The band's width is the slits' (bandwidth_nm), so a request for another width is
// refused; there is no attenuator, so intensity must be 1. White light (setSpectrum) only in zero order,
// and only if zero_order_white is set, as that is not in the manuals at hand.
#pragma once

#include <mutex>
#include <stop_token>

#include "drivers/common/device_base.h"
#include "drivers/light_source/cornerstone_protocol.h"
#include "drivers/light_source/light_source.h"
#include "drivers/transport/serial_session.h"
#include "drivers/transport/termios_serial_port.h"

namespace mvhsi::drivers {

struct CornerstoneConfig {
  std::string id = "ol490";
  transport::SerialEndpoint endpoint{.port = "", .port_where = "", .settings = {.baud = 9600}};
  bool crlf = false;  // statements end with LF (MCS260); CR LF for the B models' examples
  std::string model = "Newport/Oriel Cornerstone";
  // The installed grating's usable range; resolution_nm is the slits' bandpass (FWHM).
  LightSourceRange range{.min_nm = 380, .max_nm = 780, .resolution_nm = 10, .tunable = true};
  int grating = 0;                 // GRAT n at open; 0 leaves the grating as it is
  double shutter_ms = 100.0;       // shutter travel: reported by nothing, configured
  double move_settle_ms = 0.0;     // after the move's completion status
  double typical_move_ms = 500.0;  // switchingTime(): a planning figure for the sequencer
  bool zero_order_white = false;   // setSpectrum(white) → GOWAVE 0 (zero order): verify on the bench first
  CornerstoneTiming timing;
};

class CornerstoneLightSource final : public DeviceBase<LightSource> {
 public:
  CornerstoneLightSource(CornerstoneConfig config, Clock& clock,
                         transport::SerialPortOpener opener = transport::openTermiosPort);
  ~CornerstoneLightSource() override;

  LightSourceRange range() const override { return config_.range; }
  Status setBand(double centre_nm, double bandwidth_nm, double intensity = 1.0) override;
  Status setSpectrum(const Spectrum& spectrum) override;
  Status setOutput(bool on) override;
  StatusOr<bool> outputOn() override;
  std::chrono::nanoseconds switchingTime() const override;
  Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Spectrum emittedSpectrum() const override;

  transport::OpenPhase openPhase() const { return session_.status().phase(); }

 private:
  Status doOpen(std::stop_token cancel) override;
  // Closes the shutter first (bounded: its echo is waited for, not its status).
  void doClose() noexcept override;
  Status start(std::stop_token cancel);
  Status check(Status st) { return session_.check(std::move(st)); }
  // Waits for a move still running (session io held): bounded by the move's own deadline.
  Status finishMove(Clock::TimePoint deadline, std::stop_token cancel);
  Status startMove(double nm, bool zero_order);
  void registerProperties();

  CornerstoneConfig config_;
  Clock& clock_;
  transport::SerialSession session_;
  CornerstoneProtocol protocol_;
  mutable std::mutex state_mutex_;  // what getters read: no I/O behind a property
  std::string identity_;
  double centre_nm_ = 0;
  bool zero_order_ = false;
  bool on_ = false;
  bool moving_ = false;
  Clock::TimePoint move_deadline_{};
  Clock::TimePoint settled_at_{};
};

}  // namespace mvhsi::drivers
