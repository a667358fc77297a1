// SPDX-License-Identifier: Apache-2.0
// Trigger over GPIO lines (libgpiod 1.6, through the GpioChips seam): output lines for the DSLR shutter, the
// CCD's exposure trigger or the LCTF's TTL sync (levels and pulses), input lines with edge detection for a
// camera's strobe / exposure-active output (edges with the kernel's timestamps). Each line is requested at
// open() under the consumer name (default "mvhsid", shown by gpioinfo) and released at close(), outputs
// driven inactive first. Nothing here has met a real board: docs/drivers/gpiod.md says what needs a bench.
#pragma once

#include <map>
#include <mutex>

#include "core/base/clock.h"
#include "drivers/common/device_base.h"
#include "drivers/transport/gpio_chip.h"
#include "drivers/trigger/trigger.h"

namespace mvhsi::drivers {

struct GpiodLineConfig {
  TriggerLine line{};                // role name, direction, active_low
  std::optional<unsigned> offset{};  // the line's offset on the chip, or
  std::string kernel_name{};         // … the kernel's name for it ("GPIO17")
  GpioBias bias = GpioBias::AsIs;
  GpioDrive drive = GpioDrive::PushPull;
  GpioEdges edges = GpioEdges::Rising;  // inputs
};

struct GpiodTriggerConfig {
  std::string id = "trigger";
  std::string chip = "gpiochip0";
  std::string consumer = "mvhsid";
  std::vector<GpiodLineConfig> lines{};
  // Where each key was set ("rig.yaml:9: devices.trigger.chip", "… lines[1]"), for open()'s errors.
  std::map<std::string, std::string> where{};
};

class GpiodTrigger final : public DeviceBase<Trigger> {
 public:
  GpiodTrigger(GpiodTriggerConfig config, std::shared_ptr<GpioChips> chips, Clock& clock);
  ~GpiodTrigger() override { close(); }

  std::vector<TriggerLine> lines() const override;
  Status setLine(std::string_view line, bool active) override;
  Status pulse(std::string_view line, std::chrono::nanoseconds width) override;
  StatusOr<std::optional<EdgeEvent>> waitEdge(std::string_view line, std::chrono::nanoseconds timeout,
                                              std::stop_token cancel = {}) override;

 private:
  struct Requested {
    std::shared_ptr<GpioLine> handle;  // shared: waitEdge waits on it without holding mutex_
    bool active = false;               // outputs: the level last driven
    uint64_t edges = 0;                // inputs: edges reported
  };
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;
  StatusOr<const GpiodLineConfig*> find(std::string_view line, LineDirection direction) const;
  Status requestLocked(const GpiodLineConfig& line, size_t index);
  Status transportError(const Status& status);  // Unavailable: the chip has gone → Disconnected
  Status driveLocked(const GpiodLineConfig& line, bool active);
  void releaseLocked() noexcept;
  std::string at(const std::string& key) const;
  void registerProperties();

  GpiodTriggerConfig config_;
  std::shared_ptr<GpioChips> chips_;
  Clock& clock_;
  mutable std::mutex mutex_;
  std::unique_ptr<GpioChip> chip_;
  std::map<std::string, Requested, std::less<>> requested_{};
};

}  // namespace mvhsi::drivers
