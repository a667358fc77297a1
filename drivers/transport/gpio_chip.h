// SPDX-License-Identifier: Apache-2.0
// The GPIO transport seam: a chip, its lines and their requests, as libgpiod 1.6 models them (chip opened by
// name, path, label or number; a line requested as output or as an edge-detecting input; the request
// released when its handle goes). GpiodChips (gpio_chip_gpiod.h) is the real one, FakeGpio
// (gpio_chip_fake.h) the in-process fake the backends' tests run through. Messages name the chip and line
// ("gpiochip0 line 17: …"); the backend puts its device id in front.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::drivers {

enum class GpioBias { AsIs, Disabled, PullUp, PullDown };
enum class GpioDrive { PushPull, OpenDrain, OpenSource };
enum class GpioEdges { None, Rising, Falling, Both };

struct GpioLineSpec {
  unsigned offset = 0;
  bool output = true;
  bool active_low = false;  // values (and edges) are logical: the kernel inverts the electrical level
  GpioBias bias = GpioBias::AsIs;
  GpioDrive drive = GpioDrive::PushPull;  // outputs
  GpioEdges edges = GpioEdges::Rising;    // inputs: which edges are queued with a kernel timestamp
  bool initial_active = false;            // outputs: the level driven as soon as the line is requested
};

struct GpioLineInfo {
  unsigned offset = 0;
  std::string name{};      // the kernel's line name ("GPIO17"), may be empty
  std::string consumer{};  // who holds the line, empty if nobody
  bool used = false;
};

struct GpioEdge {
  unsigned offset = 0;
  bool rising = true;
  std::chrono::nanoseconds timestamp{0};  // the kernel's event timestamp (CLOCK_MONOTONIC on Linux ≥ 5.7)
};

// One requested line; the request is released (the line returns to the kernel) when this is destroyed.
class GpioLine {
 public:
  virtual ~GpioLine() = default;
  virtual unsigned offset() const = 0;
  // Outputs: drive the logical level.
  virtual Status set(bool active) = 0;
  // The logical level, for inputs and outputs.
  virtual StatusOr<bool> get() = 0;
  // Inputs: the next queued edge, std::nullopt when none arrives within `timeout` (which may be zero).
  virtual StatusOr<std::optional<GpioEdge>> waitEdge(std::chrono::nanoseconds timeout) = 0;
};

class GpioChip {
 public:
  virtual ~GpioChip() = default;
  virtual std::string name() const = 0;   // "gpiochip0"
  virtual std::string label() const = 0;  // the driver's label, e.g. "pinctrl-bcm2711"
  virtual unsigned numLines() const = 0;
  virtual StatusOr<GpioLineInfo> lineInfo(unsigned offset) = 0;
  // The offset of the line the kernel calls `name`; NotFound otherwise.
  virtual StatusOr<unsigned> findLine(std::string_view name) = 0;
  // OutOfRange for an offset past numLines(); Unavailable if the line is held by another consumer (the
  // message names it) or the chip has gone.
  virtual StatusOr<std::unique_ptr<GpioLine>> request(const GpioLineSpec& spec,
                                                      std::string_view consumer) = 0;
};

// Where chips come from: the machine's /dev/gpiochip* or a fake.
class GpioChips {
 public:
  virtual ~GpioChips() = default;
  // `chip` as libgpiod's OPEN_LOOKUP takes it: name ("gpiochip0"), path ("/dev/gpiochip0"), label or number.
  // NotFound naming the chips that exist (or saying there are none).
  virtual StatusOr<std::unique_ptr<GpioChip>> open(std::string_view chip) = 0;
  // "gpiochip0 [pinctrl-bcm2711] (58 lines)" for every chip present; empty when there are none.
  virtual std::vector<std::string> list() = 0;
};

// "none", "gpiochip0 [label] (N lines), …": for the NotFound message of open().
std::string describeChips(const std::vector<std::string>& chips);

}  // namespace mvhsi::drivers
