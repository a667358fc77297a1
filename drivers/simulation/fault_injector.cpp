// SPDX-License-Identifier: Apache-2.0
#include "drivers/simulation/fault_injector.h"

#include <fmt/format.h>

namespace mvhsi::drivers::simulation {

std::string_view toString(Fault fault) {
  switch (fault) {
    case Fault::None:
      return "none";
    case Fault::Timeout:
      return "timeout";
    case Fault::Disconnect:
      return "disconnect";
    case Fault::BadFrame:
      return "bad_frame";
  }
  return "?";
}

StatusOr<Fault> parseFault(std::string_view text) {
  for (Fault f : {Fault::None, Fault::Timeout, Fault::Disconnect, Fault::BadFrame})
    if (toString(f) == text) return f;
  return absl::InvalidArgumentError(
      fmt::format("unknown fault '{}' (use none, timeout, disconnect or bad_frame)", text));
}

FaultInjector::FaultInjector(bool bad_frame_supported) : bad_frame_supported_(bad_frame_supported) {}

void FaultInjector::arm(Fault fault, int64_t after, bool repeat) {
  std::lock_guard lock(mutex_);
  fault_ = fault;
  after_ = after < 0 ? 0 : after;
  remaining_ = after_;
  repeat_ = repeat;
}

Fault FaultInjector::next() {
  std::lock_guard lock(mutex_);
  if (fault_ == Fault::None) return Fault::None;
  if (remaining_ > 0) {
    --remaining_;
    return Fault::None;
  }
  const Fault f = fault_;
  if (!repeat_) fault_ = Fault::None;
  return f;
}

Fault FaultInjector::armed() const {
  std::lock_guard lock(mutex_);
  return fault_;
}

void FaultInjector::registerProperties(PropertySet& properties) {
  std::vector<std::string> kinds = {"none", "timeout", "disconnect"};
  if (bad_frame_supported_) kinds.push_back("bad_frame");
  properties.addTrailing(
      PropertyDescriptor{.name = "sim_fault",
                         .type = PropertyType::String,
                         .description = "simulator: fault to inject (fires after sim_fault_after operations)",
                         .allowed_values = kinds,
                         .settable_while_busy = true},
      [this] { return PropertyValue(std::string(toString(armed()))); },
      [this](const PropertyValue& v) -> Status {
        MVHSI_ASSIGN_OR_RETURN(Fault f, parseFault(std::get<std::string>(v)));
        int64_t after;
        bool repeat;
        {
          std::lock_guard lock(mutex_);
          after = after_;
          repeat = repeat_;
        }
        arm(f, after, repeat);
        return OkStatus();
      });
  properties.addTrailing(
      PropertyDescriptor{.name = "sim_fault_after",
                         .type = PropertyType::Int,
                         .description = "simulator: successful operations before the armed fault fires",
                         .min = 0.0,
                         .settable_while_busy = true},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(after_);
      },
      [this](const PropertyValue& v) -> Status {
        std::lock_guard lock(mutex_);
        after_ = std::get<int64_t>(v);
        remaining_ = after_;
        return OkStatus();
      });
  properties.addTrailing(
      PropertyDescriptor{.name = "sim_fault_repeat",
                         .type = PropertyType::Bool,
                         .description = "simulator: fire the fault on every operation, not just once",
                         .settable_while_busy = true},
      [this] {
        std::lock_guard lock(mutex_);
        return PropertyValue(repeat_);
      },
      [this](const PropertyValue& v) -> Status {
        std::lock_guard lock(mutex_);
        repeat_ = std::get<bool>(v);
        return OkStatus();
      });
}

}  // namespace mvhsi::drivers::simulation
