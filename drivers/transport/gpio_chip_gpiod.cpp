// SPDX-License-Identifier: Apache-2.0
#include "drivers/transport/gpio_chip_gpiod.h"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <functional>
#include <gpiod.hpp>
#include <stdexcept>
#include <system_error>

namespace mvhsi::drivers {

Status gpioStatusFromErrno(int error, std::string_view what) {
  const std::string text = fmt::format("{}: {}", what, std::strerror(error));
  switch (error) {
    case ENOENT:
      return absl::NotFoundError(text);
    case ENODEV:
    case ENXIO:
    case EIO:
      return absl::UnavailableError(text + " (the chip has gone: check the board and its driver)");
    case EBUSY:
      return absl::UnavailableError(text + " (another consumer holds the line)");
    case EACCES:
    case EPERM:
      return absl::FailedPreconditionError(
          text + " (the daemon needs the 'gpio' group and systemd/udev/70-mvhsi.rules installed)");
    case EINVAL:
    case EOPNOTSUPP:
      return absl::InvalidArgumentError(text + " (a line flag the chip or kernel does not support)");
    case ETIMEDOUT:
      return absl::DeadlineExceededError(text);
    default:
      return absl::UnavailableError(text);
  }
}

namespace {

// Runs a libgpiod call, turning its exceptions into a Status that starts with `what`.
template <typename F>
auto guarded(std::string_view what, F&& f) -> StatusOr<decltype(f())> {
  try {
    return f();
  } catch (const std::system_error& e) {
    return gpioStatusFromErrno(e.code().value(), what);
  } catch (const std::out_of_range& e) {
    return absl::OutOfRangeError(fmt::format("{}: {}", what, e.what()));
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("{}: {}", what, e.what()));
  }
}

Status guardedVoid(std::string_view what, const std::function<void()>& f) {
  auto r = guarded(what, [&] {
    f();
    return true;
  });
  return r.status();
}

class GpiodLine final : public GpioLine {
 public:
  GpiodLine(gpiod::line line, std::string who) : line_(std::move(line)), who_(std::move(who)) {}
  ~GpiodLine() override {
    try {
      line_.release();
    } catch (const std::exception&) {
      // The chip has gone: the kernel released the line with its file descriptor.
    }
  }

  unsigned offset() const override { return line_.offset(); }

  Status set(bool active) override {
    return guardedVoid(who_ + ": set", [&] { line_.set_value(active ? 1 : 0); });
  }

  StatusOr<bool> get() override {
    return guarded(who_ + ": get", [&] { return line_.get_value() != 0; });
  }

  StatusOr<std::optional<GpioEdge>> waitEdge(std::chrono::nanoseconds timeout) override {
    return guarded(who_ + ": waiting for an edge", [&]() -> std::optional<GpioEdge> {
      if (!line_.event_wait(timeout)) return std::nullopt;
      const gpiod::line_event e = line_.event_read();
      return GpioEdge{.offset = line_.offset(),
                      .rising = e.event_type == gpiod::line_event::RISING_EDGE,
                      .timestamp = e.timestamp};
    });
  }

 private:
  gpiod::line line_;
  std::string who_;
};

class GpiodChip final : public GpioChip {
 public:
  explicit GpiodChip(gpiod::chip chip) : chip_(std::move(chip)), name_(chip_.name()), label_(chip_.label()) {}

  std::string name() const override { return name_; }
  std::string label() const override { return label_; }
  unsigned numLines() const override { return chip_.num_lines(); }

  StatusOr<GpioLineInfo> lineInfo(unsigned offset) override {
    return guarded(fmt::format("{} line {}", name_, offset), [&] {
      const gpiod::line l = chip_.get_line(offset);
      return GpioLineInfo{.offset = offset, .name = l.name(), .consumer = l.consumer(), .used = l.is_used()};
    });
  }

  StatusOr<unsigned> findLine(std::string_view name) override {
    auto found = guarded(fmt::format("{}: finding line '{}'", name_, name),
                         [&] { return chip_.find_line(std::string(name)); });
    if (!found.ok()) return found.status();
    if (!*found)
      return absl::NotFoundError(
          fmt::format("{}: no line named '{}' (gpioinfo {} lists them)", name_, name, name_));
    return found->offset();
  }

  StatusOr<std::unique_ptr<GpioLine>> request(const GpioLineSpec& spec, std::string_view consumer) override {
    const std::string who = fmt::format("{} line {}", name_, spec.offset);
    if (spec.offset >= chip_.num_lines())
      return absl::OutOfRangeError(fmt::format("{}: the chip has {} lines (offsets 0..{})", who,
                                               chip_.num_lines(), chip_.num_lines() - 1));
    gpiod::line_request req;
    req.consumer = std::string(consumer);
    if (spec.output) {
      req.request_type = gpiod::line_request::DIRECTION_OUTPUT;
    } else {
      switch (spec.edges) {
        case GpioEdges::None:
          req.request_type = gpiod::line_request::DIRECTION_INPUT;
          break;
        case GpioEdges::Rising:
          req.request_type = gpiod::line_request::EVENT_RISING_EDGE;
          break;
        case GpioEdges::Falling:
          req.request_type = gpiod::line_request::EVENT_FALLING_EDGE;
          break;
        case GpioEdges::Both:
          req.request_type = gpiod::line_request::EVENT_BOTH_EDGES;
          break;
      }
    }
    if (spec.active_low) req.flags |= gpiod::line_request::FLAG_ACTIVE_LOW;
    if (spec.drive == GpioDrive::OpenDrain) req.flags |= gpiod::line_request::FLAG_OPEN_DRAIN;
    if (spec.drive == GpioDrive::OpenSource) req.flags |= gpiod::line_request::FLAG_OPEN_SOURCE;
    if (spec.bias == GpioBias::Disabled) req.flags |= gpiod::line_request::FLAG_BIAS_DISABLE;
    if (spec.bias == GpioBias::PullUp) req.flags |= gpiod::line_request::FLAG_BIAS_PULL_UP;
    if (spec.bias == GpioBias::PullDown) req.flags |= gpiod::line_request::FLAG_BIAS_PULL_DOWN;
    auto line = guarded(who, [&] { return chip_.get_line(spec.offset); });
    if (!line.ok()) return line.status();
    auto held = guarded(who, [&] { return std::pair(line->is_used(), line->consumer()); });
    if (held.ok() && held->first)
      return absl::UnavailableError(fmt::format("{}: busy, held by '{}' (release it or choose another line)",
                                                who, held->second.empty() ? "the kernel" : held->second));
    MVHSI_RETURN_IF_ERROR(guardedVoid(
        who + ": request", [&] { line->request(req, spec.output && spec.initial_active ? 1 : 0); }));
    return std::unique_ptr<GpioLine>(std::make_unique<GpiodLine>(*line, who));
  }

 private:
  gpiod::chip chip_;
  std::string name_;
  std::string label_;
};

std::string describe(const gpiod::chip& c) {
  return fmt::format("{} [{}] ({} lines)", c.name(), c.label(), c.num_lines());
}

}  // namespace

std::vector<std::string> GpiodChips::list() {
  std::vector<std::string> out;
  try {
    for (const gpiod::chip& c : gpiod::make_chip_iter()) out.push_back(describe(c));
  } catch (const std::exception&) {
    // No /dev (a container) or a chip that vanished while listing: report what was read.
  }
  return out;
}

StatusOr<std::unique_ptr<GpioChip>> GpiodChips::open(std::string_view chip) {
  try {
    return std::unique_ptr<GpioChip>(std::make_unique<GpiodChip>(gpiod::chip(std::string(chip))));
  } catch (const std::system_error& e) {
    const int error = e.code().value();
    if (error == ENOENT || error == ENODEV || error == ENOTTY)
      return absl::NotFoundError(
          fmt::format("no GPIO chip '{}' ({}; name a chip by gpiochipN, /dev/gpiochipN, its "
                      "label or its number, as gpiodetect lists them)",
                      chip, describeChips(list())));
    return gpioStatusFromErrno(error, fmt::format("opening GPIO chip '{}'", chip));
  } catch (const std::exception& e) {
    return absl::InternalError(fmt::format("opening GPIO chip '{}': {}", chip, e.what()));
  }
}

}  // namespace mvhsi::drivers
