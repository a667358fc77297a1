// SPDX-License-Identifier: Apache-2.0
// Simulated GPIO trigger lines on the SimWorld edge bus: an output line's rising edge is seen by every
// simulated device listening on that name (e.g. the CCD's hardware trigger input "ccd_trigger"); an input
// line reports the edges other simulated devices raise (e.g. the CCD's "ccd_exposure_active").
// Faults (sim_fault*), counted per pulse/setLine/waitEdge: timeout (waitEdge sees no edge), disconnect.
#pragma once

#include <map>
#include <mutex>

#include "drivers/simulation/sim_device.h"
#include "drivers/trigger/trigger.h"

namespace mvhsi::drivers {

struct SimTriggerConfig : simulation::SimDeviceConfig {
  SimTriggerConfig() : SimDeviceConfig("trigger", "GPIO header (simulated gpiochip0)", "SIM-GPIO-0001") {}
  std::vector<TriggerLine> lines = {
      {"dslr_shutter", LineDirection::Output, false},
      {"ccd_trigger", LineDirection::Output, false},
      {"lctf_sync", LineDirection::Output, true},  // VariSpec TTL sync is falling-edge: active low
      {"ccd_exposure_active", LineDirection::Input, false},
  };
};

class SimTrigger final : public simulation::SimDevice<Trigger> {
 public:
  SimTrigger(SimTriggerConfig config, simulation::SimWorld& world, Clock& clock);
  ~SimTrigger() override { close(); }

  std::vector<TriggerLine> lines() const override { return config_.lines; }
  Status setLine(std::string_view line, bool active) override;
  Status pulse(std::string_view line, std::chrono::nanoseconds width) override;
  StatusOr<std::optional<EdgeEvent>> waitEdge(std::string_view line, std::chrono::nanoseconds timeout,
                                              std::stop_token cancel = {}) override;

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;
  StatusOr<const TriggerLine*> find(std::string_view line, LineDirection direction) const;
  Status faultCheck(std::string_view what);
  Status drive(const TriggerLine& line, bool active);

  const SimTriggerConfig config_;
  mutable std::mutex mutex_;
  std::map<std::string, bool, std::less<>> active_;    // output lines' logical level
  std::map<std::string, uint64_t, std::less<>> seen_;  // input lines: rising edges already reported
};

}  // namespace mvhsi::drivers
