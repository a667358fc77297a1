// SPDX-License-Identifier: Apache-2.0
// TunableFilter backend for a CRi VariSpec LCTF on its USB virtual COM port (FTDI, /dev/ttyUSB*), speaking
// VarispecProtocol. open() connects, clears the controller's buffer (ESC), runs I1 / E1 if the status asks
// for them (≈ 30 s + 12 s; the open_phase property shows it, close() stops it, init_timeout_s
// bounds it), then reads the range and serial number (V?): the device's range replaces the config's. The
// settle time is configurable: the controller reports none. A hang-up or a controller that stops answering
// makes the filter Disconnected: every call is Unavailable at once until open() succeeds again.
#pragma once

#include <mutex>
#include <stop_token>

#include "drivers/common/device_base.h"
#include "drivers/transport/serial_session.h"
#include "drivers/transport/termios_serial_port.h"
#include "drivers/tunable_filter/lctf_state.h"
#include "drivers/tunable_filter/tunable_filter.h"
#include "drivers/tunable_filter/varispec_protocol.h"

namespace mvhsi::drivers {

struct VarispecConfig {
  std::string id = "lctf";
  transport::SerialEndpoint endpoint{.port = "", .port_where = "", .settings = {.baud = 9600}};
  std::string model = "CRi VariSpec";
  FilterRange range;  // until open(); then V?'s range, with this fwhm_nm
  double peak_transmission = 0.4;
  double settle_ms = 50.0;  // manual: typically 50 ms (VIS) to 150 ms (NIR, cold)
  VarispecTiming timing;
};

class VarispecTunableFilter final : public DeviceBase<TunableFilter> {
 public:
  VarispecTunableFilter(VarispecConfig config, Clock& clock,
                        transport::SerialPortOpener opener = transport::openTermiosPort);
  ~VarispecTunableFilter() override;

  FilterRange range() const override;
  Status setWavelength(double nm) override;
  StatusOr<double> wavelength() override;
  StatusOr<bool> busy() override;
  std::chrono::nanoseconds typicalSettle() const override;
  Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Passband passband(double nm) const override;

  // Hardware-stepped sweep through the palette: the filter goes to the first band now and to the next one
  // on every falling edge at its TTL Sync input (up to 128 bands), until disarmSequence().
  Status armSequence(const std::vector<double>& wavelengths_nm);
  Status disarmSequence();

  transport::OpenPhase openPhase() const { return session_.status().phase(); }
  transport::TransportStats transportStats() const { return session_.status().stats(); }

 private:
  // close() cancels a running open(): it returns Aborted within one '!' poll interval.
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;
  Status start(std::stop_token cancel);  // the controller's start-up, session_.io() held
  Status check(Status st) { return session_.check(std::move(st)); }
  void registerProperties();

  VarispecConfig config_;
  Clock& clock_;
  transport::SerialSession session_;
  VarispecProtocol protocol_;
  LctfState state_;  // what getters read: no I/O behind a property
};

}  // namespace mvhsi::drivers
