// SPDX-License-Identifier: Apache-2.0
#include "drivers/light_source/gpio_lamp.h"

#include <fmt/format.h>

namespace mvhsi::drivers {

using Code = absl::StatusCode;

GpioLamp::GpioLamp(GpioLampConfig config, std::shared_ptr<GpioChips> chips, Clock& clock)
    : BroadbandLamp(DeviceInfo{.id = config.id,
                               .kind = DeviceKind::LightSource,
                               .backend = "gpio",
                               .model = config.model,
                               .serial = "",
                               .firmware = ""},
                    config.colour_temperature_k, clock),
      config_(std::move(config)),
      chips_(std::move(chips)) {
  properties().add(
      {.name = "output_on", .type = PropertyType::Bool, .description = "lamp on (relay line active)"},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(on_);
      },
      [this](const PropertyValue& v) { return setOutput(std::get<bool>(v)); });
}

std::string GpioLamp::at(const std::string& key) const {
  auto it = config_.where.find(key);
  return it == config_.where.end() ? key : it->second;
}

Status GpioLamp::doOpen(std::stop_token) {
  std::lock_guard lock(mutex_);
  line_.reset();
  chip_.reset();
  const auto fail = [&](const Status& st, const std::string& key) {
    setState(DeviceState::Error);
    return annotate(st, fmt::format("{}: {}", who(), at(key)));
  };
  auto chip = chips_->open(config_.chip);
  if (!chip.ok()) return fail(chip.status(), "chip");
  unsigned offset = config_.offset.value_or(0);
  if (!config_.offset) {
    auto found = (*chip)->findLine(config_.line_name);
    if (!found.ok()) return fail(found.status(), "line");
    offset = *found;
  }
  auto line = (*chip)->request(
      GpioLineSpec{
          .offset = offset, .output = true, .active_low = config_.active_low, .drive = config_.drive},
      config_.consumer);
  if (!line.ok()) return fail(line.status(), "line");
  chip_ = std::move(*chip);
  line_ = std::move(*line);
  on_ = false;
  settled_at_ = clock_.now();
  return OkStatus();
}

void GpioLamp::doClose() noexcept {
  std::lock_guard lock(mutex_);
  if (line_) (void)line_->set(false);  // the kernel keeps a released line's last level: switch off first
  line_.reset();
  chip_.reset();
  on_ = false;
}

Status GpioLamp::setOutput(bool on) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  std::lock_guard lock(mutex_);
  if (!line_) return error(Code::kUnavailable, "the GPIO chip has gone: reopen the lamp");
  if (on_ == on) return OkStatus();
  if (Status st = line_->set(on); !st.ok()) {
    if (st.code() == Code::kUnavailable) {
      line_.reset();
      chip_.reset();
      setState(DeviceState::Disconnected);
    }
    return annotate(st, who());
  }
  on_ = on;
  settled_at_ = clock_.now() + fromMilliseconds(on ? config_.warmup_ms : config_.cooldown_ms);
  return OkStatus();
}

std::chrono::nanoseconds GpioLamp::switchingTime() const {
  return fromMilliseconds(std::max(config_.warmup_ms, config_.cooldown_ms));
}

Status GpioLamp::waitSettled(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  Clock::TimePoint settled;
  {
    std::lock_guard lock(mutex_);
    settled = settled_at_;
  }
  return waitUntilSettled(settled, timeout, std::move(cancel));
}

}  // namespace mvhsi::drivers
