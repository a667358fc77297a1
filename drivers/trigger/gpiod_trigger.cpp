// SPDX-License-Identifier: Apache-2.0
#include "drivers/trigger/gpiod_trigger.h"

#include <fmt/format.h>

namespace mvhsi::drivers {

using Code = absl::StatusCode;

namespace {
// One wait on the line's event queue: short, so cancel and the caller's timeout are honoured.
constexpr std::chrono::nanoseconds kEdgeSlice = std::chrono::milliseconds(50);

DeviceInfo makeInfo(const GpiodTriggerConfig& c) {
  return DeviceInfo{.id = c.id,
                    .kind = DeviceKind::Trigger,
                    .backend = "gpiod",
                    .model = "GPIO " + c.chip,
                    .serial = "",
                    .firmware = ""};
}
}  // namespace

GpiodTrigger::GpiodTrigger(GpiodTriggerConfig config, std::shared_ptr<GpioChips> chips, Clock& clock)
    : DeviceBase<Trigger>(makeInfo(config)),
      config_(std::move(config)),
      chips_(std::move(chips)),
      clock_(clock) {
  registerProperties();
}

std::string GpiodTrigger::at(const std::string& key) const {
  auto it = config_.where.find(key);
  return it == config_.where.end() ? key : it->second;
}

std::vector<TriggerLine> GpiodTrigger::lines() const {
  std::vector<TriggerLine> out;
  for (const auto& l : config_.lines) out.push_back(l.line);
  return out;
}

Status GpiodTrigger::requestLocked(const GpiodLineConfig& l, size_t index) {
  const std::string key = fmt::format("lines[{}]", index);
  unsigned offset = 0;
  if (l.offset) {
    offset = *l.offset;
  } else {
    auto found = chip_->findLine(l.kernel_name);
    if (!found.ok()) return annotate(found.status(), at(key));
    offset = *found;
  }
  const GpioLineSpec spec{.offset = offset,
                          .output = l.line.direction == LineDirection::Output,
                          .active_low = l.line.active_low,
                          .bias = l.bias,
                          .drive = l.drive,
                          .edges = l.edges,
                          .initial_active = false};
  auto handle = chip_->request(spec, config_.consumer);
  if (!handle.ok()) return annotate(handle.status(), fmt::format("{} ({})", at(key), l.line.name));
  requested_[l.line.name] = Requested{.handle = std::move(*handle)};
  return OkStatus();
}

Status GpiodTrigger::doOpen(std::stop_token) {
  std::lock_guard lock(mutex_);
  releaseLocked();
  auto chip = chips_->open(config_.chip);
  if (!chip.ok()) {
    setState(DeviceState::Error);
    return annotate(chip.status(), fmt::format("{}: {}", who(), at("chip")));
  }
  chip_ = std::move(*chip);
  for (size_t i = 0; i < config_.lines.size(); ++i) {
    Status st = requestLocked(config_.lines[i], i);
    if (!st.ok()) {
      releaseLocked();
      setState(DeviceState::Error);
      return annotate(st, who());
    }
  }
  return OkStatus();
}

void GpiodTrigger::releaseLocked() noexcept {
  for (auto& [name, r] : requested_)
    if (r.active && r.handle) (void)r.handle->set(false);  // the kernel keeps a released line's last level
  requested_.clear();
  chip_.reset();
}

void GpiodTrigger::doClose() noexcept {
  std::lock_guard lock(mutex_);
  releaseLocked();
}

StatusOr<const GpiodLineConfig*> GpiodTrigger::find(std::string_view line, LineDirection direction) const {
  for (const GpiodLineConfig& l : config_.lines) {
    if (l.line.name != line) continue;
    if (l.line.direction != direction)
      return errorf(Code::kFailedPrecondition, "line '{}' is an {} line", line,
                    l.line.direction == LineDirection::Output ? "output" : "input");
    return &l;
  }
  std::string known;
  for (const auto& l : config_.lines) known += (known.empty() ? "" : ", ") + l.line.name;
  return errorf(Code::kNotFound, "no line '{}' (configured: {})", line, known);
}

Status GpiodTrigger::transportError(const Status& status) {
  if (status.code() == Code::kUnavailable) {
    setState(DeviceState::Disconnected);
    requested_.clear();  // the handles of a vanished chip are dead; open() requests them again
    chip_.reset();
  }
  return annotate(status, who());
}

Status GpiodTrigger::driveLocked(const GpiodLineConfig& l, bool active) {
  auto it = requested_.find(l.line.name);
  if (it == requested_.end()) return error(Code::kUnavailable, "the GPIO chip has gone: reopen the trigger");
  Status st = it->second.handle->set(active);
  if (!st.ok()) return transportError(st);
  it->second.active = active;
  return OkStatus();
}

Status GpiodTrigger::setLine(std::string_view line, bool active) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_ASSIGN_OR_RETURN(const GpiodLineConfig* l, find(line, LineDirection::Output));
  std::lock_guard lock(mutex_);
  return driveLocked(*l, active);
}

Status GpiodTrigger::pulse(std::string_view line, std::chrono::nanoseconds width) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_ASSIGN_OR_RETURN(const GpiodLineConfig* l, find(line, LineDirection::Output));
  if (width <= std::chrono::nanoseconds::zero())
    return errorf(Code::kInvalidArgument, "pulse width must be positive, got {} ns", width.count());
  {
    std::lock_guard lock(mutex_);
    MVHSI_RETURN_IF_ERROR(driveLocked(*l, true));
  }
  // Not cancellable: a pulse cut short could leave a shutter half-released. The lock is not held meanwhile:
  // an exposure pulse may last seconds and the properties must still answer.
  clock_.sleepFor(width);
  std::lock_guard lock(mutex_);
  return driveLocked(*l, false);
}

StatusOr<std::optional<EdgeEvent>> GpiodTrigger::waitEdge(std::string_view line,
                                                          std::chrono::nanoseconds timeout,
                                                          std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(requireOpen());
  MVHSI_ASSIGN_OR_RETURN(const GpiodLineConfig* l, find(line, LineDirection::Input));
  // The budget is counted in the line's own waits: they take real time whichever Clock is injected.
  std::chrono::nanoseconds left = std::max(timeout, std::chrono::nanoseconds::zero());
  for (;;) {
    if (cancel.stop_requested()) return errorf(Code::kAborted, "waiting for an edge on {} cancelled", line);
    const std::chrono::nanoseconds slice = std::min(left, kEdgeSlice);
    std::shared_ptr<GpioLine> handle;
    {
      std::lock_guard lock(mutex_);
      auto it = requested_.find(l->line.name);
      if (it == requested_.end())
        return error(Code::kUnavailable, "the GPIO chip has gone: reopen the trigger");
      handle = it->second.handle;
    }
    auto edge = handle->waitEdge(slice);
    std::lock_guard lock(mutex_);
    if (!edge.ok()) return transportError(edge.status());
    if (*edge) {
      if (auto it = requested_.find(l->line.name); it != requested_.end()) ++it->second.edges;
      return std::optional<EdgeEvent>(EdgeEvent{.line = l->line.name,
                                                .edge = (*edge)->rising ? Edge::Rising : Edge::Falling,
                                                .timestamp = (*edge)->timestamp});
    }
    left -= slice;
    if (left <= std::chrono::nanoseconds::zero()) return std::optional<EdgeEvent>();
  }
}

void GpiodTrigger::registerProperties() {
  PropertySet& p = properties();
  p.add({.name = "chip",
         .type = PropertyType::String,
         .description = "GPIO chip the lines are on",
         .read_only = true},
        [this] { return PropertyValue(config_.chip); });
  for (const GpiodLineConfig& l : config_.lines) {
    const std::string name = l.line.name;
    if (l.line.direction == LineDirection::Output) {
      p.add(
          {.name = "line_" + name,
           .type = PropertyType::Bool,
           .description = "output line " + name + " (logical level)"},
          [this, name] {
            std::lock_guard lock(mutex_);
            auto it = requested_.find(name);
            return PropertyValue(it != requested_.end() && it->second.active);
          },
          [this, name](const PropertyValue& v) { return setLine(name, std::get<bool>(v)); });
    } else {
      p.add({.name = "edges_" + name,
             .type = PropertyType::Int,
             .description = "edges reported on input line " + name},
            [this, name] {
              std::lock_guard lock(mutex_);
              auto it = requested_.find(name);
              return PropertyValue(int64_t(it == requested_.end() ? 0 : it->second.edges));
            });
    }
  }
}

}  // namespace mvhsi::drivers
