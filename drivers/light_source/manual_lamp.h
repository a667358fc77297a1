// SPDX-License-Identifier: Apache-2.0
// Broadband lamp (LCTF mode) that the operator switches by hand: setOutput() records the wanted state and
// waitSettled() asks the operator through the injected OperatorPrompter ("switch the lamp ON, then
// acknowledge") and waits for the acknowledgement (operator_timeout_s, not the settle timeout), then
// warmup_ms for the light to settle (the settle timeout counts from the acknowledgement). outputOn() is the
// last acknowledged state. Software cannot switch this lamp off: close() cannot leave it safe, and the
// sequencer's setOutput(false) + waitSettled() at the end of a capture is what asks for it.
#pragma once

#include <optional>

#include "drivers/light_source/broadband_lamp.h"
#include "drivers/light_source/operator_prompter.h"

namespace mvhsi::drivers {

struct ManualLampConfig {
  std::string id = "lamp";
  std::string model = "Broadband lamp (switched by the operator)";
  std::string name = "the lamp";  // how the prompts call it: "the halogen ring light"
  double warmup_ms = 2000;        // after the acknowledgement of ON, before the light counts as stable
  // How long the operator has to acknowledge a switch; none: as long as it takes (an abort still ends the
  // wait), like the capture's own prompts. A person is not a device: the settle timeout is not theirs.
  std::optional<double> operator_timeout_s;
  double colour_temperature_k = 3200;
};

class ManualLamp final : public BroadbandLamp {
 public:
  ManualLamp(ManualLampConfig config, std::shared_ptr<OperatorPrompter> prompter, Clock& clock);
  ~ManualLamp() override { close(); }

  Status setOutput(bool on) override;
  std::chrono::nanoseconds switchingTime() const override;
  Status waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel = {}) override;

 private:
  Status doOpen(std::stop_token cancel) override;
  void doClose() noexcept override;

  ManualLampConfig config_;
  std::shared_ptr<OperatorPrompter> prompter_;
  std::mutex asking_;            // one prompt at a time
  std::optional<bool> pending_;  // mutex_: asked for, not yet acknowledged
};

}  // namespace mvhsi::drivers
