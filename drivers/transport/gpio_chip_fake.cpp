// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/gpio_chip_fake.h"

#include <fmt/format.h>

namespace mvhsi::drivers {

namespace {
Status vanishedError(std::string_view chip) {
  return absl::UnavailableError(
      fmt::format("{}: No such device (the chip has gone: check the board and its driver)", chip));
}
}  // namespace

class FakeGpioLine final : public GpioLine {
 public:
  FakeGpioLine(FakeGpio& gpio, std::string chip, unsigned offset)
      : gpio_(gpio), chip_(std::move(chip)), offset_(offset) {}
  ~FakeGpioLine() override {
    std::lock_guard lock(gpio_.mutex_);
    if (FakeGpio::Line* l = gpio_.findLine(chip_, offset_)) {
      l->requested = false;
      l->consumer.clear();
      l->edges.clear();
    }
  }

  unsigned offset() const override { return offset_; }

  Status set(bool active) override {
    std::lock_guard lock(gpio_.mutex_);
    MVHSI_ASSIGN_OR_RETURN(FakeGpio::Line * l, live());
    if (!l->spec.output)
      return absl::FailedPreconditionError(fmt::format("{} line {}: set on an input line", chip_, offset_));
    if (l->active != active) l->transitions.push_back({gpio_.clock_.now(), active});
    l->active = active;
    return OkStatus();
  }

  StatusOr<bool> get() override {
    std::lock_guard lock(gpio_.mutex_);
    MVHSI_ASSIGN_OR_RETURN(FakeGpio::Line * l, live());
    return l->active;
  }

  StatusOr<std::optional<GpioEdge>> waitEdge(std::chrono::nanoseconds timeout) override {
    std::unique_lock lock(gpio_.mutex_);
    MVHSI_ASSIGN_OR_RETURN(FakeGpio::Line * l, live());
    if (l->spec.output || l->spec.edges == GpioEdges::None)
      return absl::FailedPreconditionError(
          fmt::format("{} line {}: not requested for edge events", chip_, offset_));
    // Like poll() on the line's event fd: a real-time wait, woken by an injected edge or a vanishing chip.
    gpio_.edge_cv_.wait_for(lock, timeout, [&] {
      FakeGpio::Line* now = gpio_.findLine(chip_, offset_);
      return !now || gpio_.findChip(chip_)->vanished || !now->edges.empty();
    });
    MVHSI_ASSIGN_OR_RETURN(l, live());
    if (l->edges.empty()) return std::optional<GpioEdge>();
    GpioEdge e = l->edges.front();
    l->edges.pop_front();
    return std::optional<GpioEdge>(e);
  }

 private:
  StatusOr<FakeGpio::Line*> live() {
    FakeGpio::Chip* c = gpio_.findChip(chip_);
    if (!c || c->vanished) return vanishedError(chip_);
    return &c->lines[offset_];
  }

  FakeGpio& gpio_;
  std::string chip_;
  unsigned offset_;
};

class FakeGpioChip final : public GpioChip {
 public:
  FakeGpioChip(FakeGpio& gpio, std::string name, std::string label, unsigned num_lines)
      : gpio_(gpio), name_(std::move(name)), label_(std::move(label)), num_lines_(num_lines) {}

  std::string name() const override { return name_; }
  std::string label() const override { return label_; }
  unsigned numLines() const override { return num_lines_; }

  StatusOr<GpioLineInfo> lineInfo(unsigned offset) override {
    std::lock_guard lock(gpio_.mutex_);
    MVHSI_RETURN_IF_ERROR(check(offset));
    const FakeGpio::Line& l = gpio_.findChip(name_)->lines[offset];
    return GpioLineInfo{
        .offset = offset, .name = l.name, .consumer = l.consumer, .used = !l.consumer.empty()};
  }

  StatusOr<unsigned> findLine(std::string_view name) override {
    std::lock_guard lock(gpio_.mutex_);
    const FakeGpio::Chip* c = gpio_.findChip(name_);
    if (!c || c->vanished) return vanishedError(name_);
    for (unsigned i = 0; i < c->lines.size(); ++i)
      if (c->lines[i].name == name) return i;
    return absl::NotFoundError(
        fmt::format("{}: no line named '{}' (gpioinfo {} lists them)", name_, name, name_));
  }

  StatusOr<std::unique_ptr<GpioLine>> request(const GpioLineSpec& spec, std::string_view consumer) override {
    std::lock_guard lock(gpio_.mutex_);
    MVHSI_RETURN_IF_ERROR(check(spec.offset));
    FakeGpio::Line& l = gpio_.findChip(name_)->lines[spec.offset];
    if (!l.consumer.empty())
      return absl::UnavailableError(
          fmt::format("{} line {}: busy, held by '{}' (release it or choose another line)", name_,
                      spec.offset, l.consumer));
    l.requested = true;
    l.consumer = std::string(consumer);
    l.spec = spec;
    l.edges.clear();
    const bool level = spec.output && spec.initial_active;
    if (spec.output && level != l.active) l.transitions.push_back({gpio_.clock_.now(), level});
    if (spec.output) l.active = level;
    return std::unique_ptr<GpioLine>(std::make_unique<FakeGpioLine>(gpio_, name_, spec.offset));
  }

 private:
  Status check(unsigned offset) const {
    const FakeGpio::Chip* c = gpio_.findChip(name_);
    if (!c || c->vanished) return vanishedError(name_);
    if (offset >= c->lines.size())
      return absl::OutOfRangeError(fmt::format("{} line {}: the chip has {} lines (offsets 0..{})", name_,
                                               offset, c->lines.size(), c->lines.size() - 1));
    return OkStatus();
  }

  FakeGpio& gpio_;
  std::string name_, label_;
  unsigned num_lines_;
};

void FakeGpio::addChip(std::string name, std::string label, unsigned num_lines,
                       std::vector<std::string> names) {
  std::lock_guard lock(mutex_);
  Chip c{.name = name, .label = std::move(label), .lines = std::vector<Line>(num_lines)};
  for (size_t i = 0; i < names.size() && i < num_lines; ++i) c.lines[i].name = names[i];
  chips_[std::move(name)] = std::move(c);
}

FakeGpio::Chip* FakeGpio::findChip(std::string_view chip) {
  auto it = chips_.find(chip);
  return it == chips_.end() ? nullptr : &it->second;
}
const FakeGpio::Chip* FakeGpio::findChip(std::string_view chip) const {
  auto it = chips_.find(chip);
  return it == chips_.end() ? nullptr : &it->second;
}
FakeGpio::Line* FakeGpio::findLine(std::string_view chip, unsigned offset) {
  Chip* c = findChip(chip);
  return c && offset < c->lines.size() ? &c->lines[offset] : nullptr;
}
const FakeGpio::Line* FakeGpio::findLine(std::string_view chip, unsigned offset) const {
  const Chip* c = findChip(chip);
  return c && offset < c->lines.size() ? &c->lines[offset] : nullptr;
}

std::vector<std::string> FakeGpio::list() {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  for (const auto& [name, c] : chips_)
    if (!c.vanished) out.push_back(fmt::format("{} [{}] ({} lines)", name, c.label, c.lines.size()));
  return out;
}

StatusOr<std::unique_ptr<GpioChip>> FakeGpio::open(std::string_view chip) {
  std::unique_lock lock(mutex_);
  for (const auto& [name, c] : chips_) {
    if (c.vanished) continue;
    if (name == chip || "/dev/" + name == chip || c.label == chip)
      return std::unique_ptr<GpioChip>(std::make_unique<FakeGpioChip>(*this, name, c.label, c.lines.size()));
  }
  lock.unlock();
  return absl::NotFoundError(
      fmt::format("no GPIO chip '{}' ({}; name a chip by gpiochipN, /dev/gpiochipN, its "
                  "label or its number, as gpiodetect lists them)",
                  chip, describeChips(list())));
}

void FakeGpio::vanish(std::string_view chip) {
  {
    std::lock_guard lock(mutex_);
    if (Chip* c = findChip(chip)) c->vanished = true;
  }
  edge_cv_.notify_all();
}

void FakeGpio::occupy(std::string_view chip, unsigned offset, std::string consumer) {
  std::lock_guard lock(mutex_);
  if (Line* l = findLine(chip, offset)) l->consumer = std::move(consumer);
}

void FakeGpio::injectEdge(std::string_view chip, unsigned offset, bool rising,
                          std::chrono::nanoseconds timestamp) {
  {
    std::lock_guard lock(mutex_);
    Line* l = findLine(chip, offset);
    if (!l || !l->requested || l->spec.output) return;
    l->active = rising;
    const GpioEdges e = l->spec.edges;
    if (e == GpioEdges::Both || (rising && e == GpioEdges::Rising) || (!rising && e == GpioEdges::Falling))
      l->edges.push_back({.offset = offset, .rising = rising, .timestamp = timestamp});
  }
  edge_cv_.notify_all();
}

std::vector<FakeGpio::Transition> FakeGpio::transitions(std::string_view chip, unsigned offset) const {
  std::lock_guard lock(mutex_);
  const Line* l = findLine(chip, offset);
  return l ? l->transitions : std::vector<Transition>{};
}

bool FakeGpio::requested(std::string_view chip, unsigned offset) const {
  std::lock_guard lock(mutex_);
  const Line* l = findLine(chip, offset);
  return l && l->requested;
}

std::string FakeGpio::consumer(std::string_view chip, unsigned offset) const {
  std::lock_guard lock(mutex_);
  const Line* l = findLine(chip, offset);
  return l ? l->consumer : std::string();
}

GpioLineSpec FakeGpio::spec(std::string_view chip, unsigned offset) const {
  std::lock_guard lock(mutex_);
  const Line* l = findLine(chip, offset);
  return l ? l->spec : GpioLineSpec{};
}

}  // namespace mvhsi::drivers
