// SPDX-License-Identifier: Apache-2.0
#include "drivers/trigger/sim_trigger.h"

namespace mvhsi::drivers {

using simulation::Fault;
using Code = absl::StatusCode;

SimTrigger::SimTrigger(SimTriggerConfig config, simulation::SimWorld& world, Clock& clock)
    : SimDevice(config, DeviceKind::Trigger, world, clock, /*frames=*/false), config_(std::move(config)) {
  PropertySet& p = properties();
  for (const TriggerLine& l : config_.lines) {
    const std::string name = l.name;
    if (l.direction == LineDirection::Output) {
      p.add(
          {.name = "line_" + name,
           .type = PropertyType::Bool,
           .description = "output line " + name + " (logical level)"},
          [this, name] {
            std::lock_guard lock(mutex_);
            auto it = active_.find(name);
            return PropertyValue(it != active_.end() && it->second);
          },
          [this, name](const PropertyValue& v) { return setLine(name, std::get<bool>(v)); });
    } else {
      p.add({.name = "edges_" + name,
             .type = PropertyType::Int,
             .description = "rising edges seen on input line " + name},
            [this, name] { return PropertyValue(int64_t(world_.risingEdges(name))); });
    }
  }
}

Status SimTrigger::doOpen(std::stop_token) {
  std::lock_guard lock(mutex_);
  active_.clear();
  seen_.clear();
  for (const TriggerLine& l : config_.lines)
    if (l.direction == LineDirection::Input) seen_[l.name] = world_.risingEdges(l.name);
  return OkStatus();
}

void SimTrigger::doClose() noexcept {
  std::lock_guard lock(mutex_);
  active_.clear();  // released lines fall back to inactive
}

StatusOr<const TriggerLine*> SimTrigger::find(std::string_view line, LineDirection direction) const {
  for (const TriggerLine& l : config_.lines) {
    if (l.name != line) continue;
    if (l.direction != direction)
      return errorf(Code::kFailedPrecondition, "line '{}' is an {} line", line,
                    l.direction == LineDirection::Output ? "output" : "input");
    return &l;
  }
  std::string known;
  for (const TriggerLine& l : config_.lines) known += (known.empty() ? "" : ", ") + l.name;
  return errorf(Code::kNotFound, "no line '{}' (configured: {})", line, known);
}

Status SimTrigger::faultCheck(std::string_view what) {
  if (nextFault() == Fault::Disconnect)
    return disconnect(fmt::format("gpiochip vanished during {} (simulated disconnect)", what));
  return OkStatus();
}

Status SimTrigger::drive(const TriggerLine& line, bool active) {
  bool was;
  {
    std::lock_guard lock(mutex_);
    was = active_[line.name];
    active_[line.name] = active;
  }
  // The electrical level is inverted for active-low lines; listeners on the bus see logical edges.
  if (active != was) world_.raiseEdge(line.name, active);
  return OkStatus();
}

Status SimTrigger::setLine(std::string_view line, bool active) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_ASSIGN_OR_RETURN(const TriggerLine* l, find(line, LineDirection::Output));
  MVHSI_RETURN_IF_ERROR(faultCheck("setLine"));
  return drive(*l, active);
}

Status SimTrigger::pulse(std::string_view line, std::chrono::nanoseconds width) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_ASSIGN_OR_RETURN(const TriggerLine* l, find(line, LineDirection::Output));
  if (width <= std::chrono::nanoseconds::zero())
    return errorf(Code::kInvalidArgument, "pulse width must be positive, got {} ns", width.count());
  MVHSI_RETURN_IF_ERROR(faultCheck("pulse"));
  MVHSI_RETURN_IF_ERROR(drive(*l, true));
  if (!zeroLatency()) clock_.sleepFor(width);
  return drive(*l, false);
}

StatusOr<std::optional<EdgeEvent>> SimTrigger::waitEdge(std::string_view line,
                                                        std::chrono::nanoseconds timeout,
                                                        std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_ASSIGN_OR_RETURN(const TriggerLine* l, find(line, LineDirection::Input));
  const Fault fault = nextFault();
  if (fault == Fault::Disconnect)
    return disconnect("gpiochip vanished while waiting for an edge (simulated disconnect)");
  const Clock::TimePoint deadline = clock_.now() + timeout;
  for (;;) {
    if (fault != Fault::Timeout) {  // a timeout fault hides every edge until the deadline
      std::lock_guard lock(mutex_);
      uint64_t& seen = seen_[l->name];
      if (world_.risingEdges(l->name) > seen) {
        ++seen;
        const auto t = world_.risingEdgeTime(l->name, seen);
        return std::optional<EdgeEvent>(
            EdgeEvent{.line = l->name,
                      .edge = Edge::Rising,
                      .timestamp = t ? t->time_since_epoch() : std::chrono::nanoseconds{}});
      }
    }
    if (clock_.now() >= deadline) return std::optional<EdgeEvent>();
    MVHSI_RETURN_IF_ERROR(waitUntil(std::min(deadline, clock_.now() + std::chrono::milliseconds(1)), cancel,
                                    "waiting for an edge"));
  }
}

}  // namespace mvhsi::drivers
