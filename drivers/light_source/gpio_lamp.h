// SPDX-License-Identifier: Apache-2.0
// Broadband lamp (LCTF mode) switched by one GPIO output line: a relay or SSR on the lamp's supply, or the
// shutter of a lamp that stays lit. On/off only (setBand/setSpectrum → FailedPrecondition); a change is
// stable after warmup_ms (on) or cooldown_ms (off), which the lamp cannot report: measure them. The emitted
// spectrum is recorded as a Planck spectrum at colour_temperature_k, as for the simulated lamp. close()
// drives the line inactive (lamp off) before releasing it: the kernel keeps a released line's last level.
#pragma once

#include <map>

#include "drivers/light_source/broadband_lamp.h"
#include "drivers/transport/gpio_chip.h"

namespace mvhsi::drivers {

struct GpioLampConfig {
  std::string id = "lamp";
  std::string model = "Broadband lamp on a GPIO relay";
  std::string chip = "gpiochip0";
  std::optional<unsigned> offset;  // the relay's line, or
  std::string line_name;           // … the kernel's name for it
  bool active_low = false;         // relay boards that switch on a low input
  GpioDrive drive = GpioDrive::PushPull;
  std::string consumer = "mvhsid";
  double warmup_ms = 2000;   // halogen: seconds to a stable output
  double cooldown_ms = 500;  // until the light has gone
  double colour_temperature_k = 3200;
  std::map<std::string, std::string> where;  // key → "file:line: devices.lamp.key"
};

class GpioLamp final : public BroadbandLamp {
 public:
  GpioLamp(GpioLampConfig config, std::shared_ptr<GpioChips> chips, Clock& clock);
  ~GpioLamp() override { close(); }

  Status setOutput(bool on) override;
  std::chrono::nanoseconds switchingTime() const override;
  Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;
  std::string at(const std::string& key) const;

  GpioLampConfig config_;
  std::shared_ptr<GpioChips> chips_;
  std::unique_ptr<GpioChip> chip_;  // mutex_
  std::unique_ptr<GpioLine> line_;  // mutex_
};

}  // namespace mvhsi::drivers
