// SPDX-License-Identifier: Apache-2.0
// In-process GPIO chips for tests: lines that record every level they are driven to (with the injected
// clock's time), inputs whose edges a test injects (from any thread), and faults a real board shows: the chip
// vanishing (every call then fails as a removed gpiochip does, ENODEV → Unavailable) and a line held by
// another consumer (EBUSY). Same errors as GpiodChips, so a backend's error paths are tested as they run.
#pragma once

#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>

#include "core/base/clock.h"
#include "drivers/transport/gpio_chip.h"

namespace mvhsi::drivers {

class FakeGpio final : public GpioChips {
 public:
  struct Transition {
    Clock::TimePoint at;
    bool active = false;  // logical level
  };

  explicit FakeGpio(Clock& clock) : clock_(clock) {}

  // Adds a chip; `line_names` (may be shorter than num_lines) are the kernel's line names.
  void addChip(std::string name, std::string label, unsigned num_lines,
               std::vector<std::string> line_names = {});

  StatusOr<std::unique_ptr<GpioChip>> open(std::string_view chip) override;
  std::vector<std::string> list() override;

  // Faults.
  void vanish(std::string_view chip);  // unplugged: open() fails and every open handle returns Unavailable
  void occupy(std::string_view chip, unsigned offset, std::string consumer);  // another process holds it
  // Inputs: queue an edge on a requested line (as the kernel would, if its edge type was requested).
  void injectEdge(std::string_view chip, unsigned offset, bool rising, std::chrono::nanoseconds timestamp);

  // Observations.
  std::vector<Transition> transitions(std::string_view chip, unsigned offset) const;
  bool requested(std::string_view chip, unsigned offset) const;
  std::string consumer(std::string_view chip, unsigned offset) const;
  GpioLineSpec spec(std::string_view chip, unsigned offset) const;  // of the current or last request

 private:
  friend class FakeGpioChip;
  friend class FakeGpioLine;
  struct Line {
    std::string name;
    std::string consumer;
    bool requested = false;
    GpioLineSpec spec;
    bool active = false;
    std::vector<Transition> transitions;
    std::deque<GpioEdge> edges;
  };
  struct Chip {
    std::string name, label;
    bool vanished = false;
    std::vector<Line> lines;
  };
  Chip* findChip(std::string_view chip);
  const Chip* findChip(std::string_view chip) const;
  Line* findLine(std::string_view chip, unsigned offset);
  const Line* findLine(std::string_view chip, unsigned offset) const;

  Clock& clock_;
  mutable std::mutex mutex_;
  std::condition_variable edge_cv_;
  std::map<std::string, Chip, std::less<>> chips_;
};

}  // namespace mvhsi::drivers
