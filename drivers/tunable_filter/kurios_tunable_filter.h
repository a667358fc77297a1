// SPDX-License-Identifier: Apache-2.0
// TunableFilter backend for a Thorlabs Kurios LCTF controller on its USB virtual COM port, speaking
// KuriosProtocol at 115200 8N1. open() identifies the controller (*idn?), reads the head's range (SP?),
// waits through initialising and warming up (ST?; the open_phase property shows it, close() stops it,
// ready_timeout_s bounds it), then selects manual output (OM=1) and the configured bandwidth mode
// (BW=). The controller reports no settling, so the settle time is configured. A hang-up or silence makes
// the filter Disconnected until open() succeeds again.
#pragma once

#include <mutex>
#include <stop_token>

#include "drivers/common/device_base.h"
#include "drivers/transport/serial_session.h"
#include "drivers/transport/termios_serial_port.h"
#include "drivers/tunable_filter/kurios_protocol.h"
#include "drivers/tunable_filter/lctf_state.h"
#include "drivers/tunable_filter/tunable_filter.h"

namespace mvhsi::drivers {

struct KuriosConfig {
  std::string id = "lctf";
  transport::SerialEndpoint endpoint{.port = "", .port_where = "", .settings = {.baud = 115200}};
  std::string model = "Thorlabs Kurios";
  FilterRange range{.min_nm = 420, .max_nm = 730, .fwhm_nm = 0};  // until open(); fwhm from the config
  KuriosBandwidth bandwidth = KuriosBandwidth::Wide;
  double peak_transmission = 0.4;
  double settle_ms = 50.0;
  int sequence_step_ms = 50;  // SS= time interval (used by the internal-clock mode only)
  KuriosTiming timing;
};

std::string_view toString(KuriosBandwidth bandwidth);

class KuriosTunableFilter final : public DeviceBase<TunableFilter> {
 public:
  KuriosTunableFilter(KuriosConfig config, Clock& clock,
                      transport::SerialPortOpener opener = transport::openTermiosPort);
  ~KuriosTunableFilter() override;

  FilterRange range() const override;
  Status setWavelength(double nm) override;
  StatusOr<double> wavelength() override;
  StatusOr<bool> busy() override;
  std::chrono::nanoseconds typicalSettle() const override;
  Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;
  Passband passband(double nm) const override;

  // Hardware-stepped sweep: the sequence (SS=) with output mode 3, one step per external trigger pulse;
  // the filter sits at the first band once armed. disarmSequence() returns to manual mode.
  Status armSequence(const std::vector<double>& wavelengths_nm);
  Status disarmSequence();
  Status setBandwidth(KuriosBandwidth bandwidth);

  transport::OpenPhase openPhase() const { return session_.status().phase(); }

 private:
  // close() cancels a running open(): it returns Aborted within one ST? poll interval.
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;
  Status start(std::stop_token cancel);
  Status check(Status st) { return session_.check(std::move(st)); }
  void registerProperties();

  KuriosConfig config_;
  Clock& clock_;
  transport::SerialSession session_;
  KuriosProtocol protocol_;
  LctfState state_;                 // what getters read: no I/O behind a property
  mutable std::mutex extra_mutex_;  // the Kurios' own read-outs below
  KuriosBandwidth bandwidth_;
  std::string identity_;
  double temperature_c_ = 0;
};

}  // namespace mvhsi::drivers
