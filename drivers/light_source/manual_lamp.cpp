// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/manual_lamp.h"

#include <fmt/format.h>

namespace mvhsi::drivers {

using Code = absl::StatusCode;

ManualLamp::ManualLamp(ManualLampConfig config, std::shared_ptr<OperatorPrompter> prompter, Clock& clock)
    : BroadbandLamp(DeviceInfo{.id = config.id,
                               .kind = DeviceKind::LightSource,
                               .backend = "manual",
                               .model = config.model,
                               .serial = "",
                               .firmware = ""},
                    config.colour_temperature_k, clock),
      config_(std::move(config)),
      prompter_(std::move(prompter)) {
  PropertySet& p = properties();
  p.add(
      {.name = "output_on",
       .type = PropertyType::Bool,
       .description = "lamp on, as the operator last acknowledged (setting it asks the operator)"},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(on_);
      },
      [this](const PropertyValue& v) { return setOutput(std::get<bool>(v)); });
  p.add({.name = "awaiting_operator",
         .type = PropertyType::Bool,
         .description = "a switch is asked for and not yet acknowledged",
         .read_only = true},
        [this] {
          std::lock_guard lock(mutex_);
          return PropertyValue(pending_.has_value());
        });
}

Status ManualLamp::doOpen(std::stop_token) {
  if (!prompter_)
    return error(Code::kFailedPrecondition,
                 "a manual lamp needs a way to ask the operator, and this daemon has none configured");
  std::lock_guard lock(mutex_);
  // Nobody knows whether it is on: the first setOutput() asks, whatever was acknowledged before.
  on_ = false;
  pending_.reset();
  settled_at_ = clock_.now();
  return OkStatus();
}

void ManualLamp::doClose() noexcept {
  std::lock_guard lock(mutex_);
  pending_.reset();
}

Status ManualLamp::setOutput(bool on) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(mutex_);
  if (on == on_ && !pending_) return OkStatus();
  pending_ = on;
  return OkStatus();
}

std::chrono::nanoseconds ManualLamp::switchingTime() const { return fromMilliseconds(config_.warmup_ms); }

Status ManualLamp::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard asking(asking_);
  std::optional<bool> want;
  {
    std::lock_guard lock(mutex_);
    want = pending_;
  }
  if (want) {
    const std::string instruction =
        fmt::format("Switch {} {}, then acknowledge.", config_.name, *want ? "ON" : "OFF");
    std::optional<std::chrono::nanoseconds> operator_timeout;
    if (config_.operator_timeout_s)
      operator_timeout = std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::duration<double>(*config_.operator_timeout_s));
    Status st = prompter_->ask(OperatorRequest{.device_id = config_.id, .instruction = instruction},
                               operator_timeout, cancel);
    if (!st.ok())
      return annotate(st, fmt::format("{}: waiting for the operator to switch {} {}", who(), config_.name,
                                      *want ? "on" : "off"));
    std::lock_guard lock(mutex_);
    if (pending_ == want) pending_.reset();  // a newer request stays pending
    on_ = *want;
    settled_at_ = clock_.now() + (*want ? fromMilliseconds(config_.warmup_ms) : Clock::Duration::zero());
  }
  const Clock::TimePoint deadline = clock_.now() + timeout;
  Clock::TimePoint settled;
  {
    std::lock_guard lock(mutex_);
    settled = settled_at_;
  }
  return waitUntilSettled(settled, std::max(Clock::Duration::zero(), deadline - clock_.now()),
                          std::move(cancel));
}

}  // namespace mvhsi::drivers
