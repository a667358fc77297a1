// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>

#include "core/base/status.h"
#include "drivers/common/property.h"

namespace mvhsi::drivers {

enum class DeviceKind { StillCamera, FrameCamera, TunableFilter, LightSource, Trigger };

// Lifecycle shared by every device: Closed --open()--> Ready <--> Busy; any --(fault)--> Error or
// Disconnected; close() from any state returns to Closed. A call that needs Ready/Busy in another state
// returns FailedPrecondition naming the state.
enum class DeviceState { Closed, Ready, Busy, Error, Disconnected };

std::string_view toString(DeviceKind kind);
std::string_view toString(DeviceState state);

struct DeviceInfo {
  std::string id{};  // role name from the rig config: "dslr", "ccd", "lctf", "ol490", "lamp", "trigger"
  DeviceKind kind = DeviceKind::FrameCamera;
  std::string backend{};  // "sim", "aravis", "varispec", "gphoto2", "gpiod", …
  std::string model{};    // "Hamamatsu C4742-80-12AG (simulated)"
  std::string serial{};
  std::string firmware{};
};

// A change of a device's lifecycle state as its backend saw it: the connection lost or back, a fault.
struct StateChange {
  DeviceState from = DeviceState::Closed;
  DeviceState to = DeviceState::Closed;
  std::string reason{};  // what the backend knows ("control lost", "serial port hung up"); may be empty
};
using StateObserver = std::function<void(const DeviceInfo& device, const StateChange& change)>;

// Counters of the link to a device ("frames", "missing_packets", "resent_packets", "timeouts", …), shown by
// `mvhsictl devices`; which ones a backend keeps is its own business.
using TransportStatistics = std::map<std::string, int64_t>;

// Base of every device interface. Errors follow docs/conventions.md: the message starts with the device id
// and backend ("ccd (sim): …") and names the cause; codes: Unavailable = disconnected/not answering,
// DeadlineExceeded = timeout, OutOfRange = setting outside the device's range, InvalidArgument = malformed
// setting, FailedPrecondition = wrong state, DataLoss = corrupt frame/transfer, Aborted = cancelled.
class Device {
 public:
  virtual ~Device() = default;
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  // A copy: model, serial and firmware become what the device reported once an open() learned them.
  virtual DeviceInfo info() const = 0;
  virtual DeviceState state() const = 0;

  // Connects and initialises; idempotent when already Ready. After Error/Disconnected, open() retries.
  virtual Status open() = 0;
  // Leaves the hardware safe (light off, acquisition stopped) and releases it. Never throws.
  virtual void close() noexcept = 0;

  virtual PropertySet& properties() = 0;
  virtual const PropertySet& properties() const = 0;

  // Called on every state change, from whichever thread saw it (a camera's event thread, a call that found
  // the device gone): it must only queue work, never call back into the device. One observer (the daemon's
  // device manager); a second call replaces the first.
  virtual void setStateObserver(StateObserver observer) = 0;
  // Never waits for the device (counters the backend keeps as it goes).
  virtual TransportStatistics transportStatistics() const = 0;

 protected:
  Device() = default;
};

}  // namespace mvhsi::drivers
