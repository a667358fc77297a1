// SPDX-License-Identifier: Apache-2.0
// The base every device backend derives from, in the spirit of Micro-Manager's CDeviceBase<T>:
//
//   class VarispecFilter final : public DeviceBase<TunableFilter> { … };
//
// DeviceBase owns the identity (DeviceInfo), the lifecycle state, the PropertySet and the error prefix
// ("lctf (varispec): "), and implements Device's info/state/open/close/properties once. A backend writes
// doOpen() and doClose() and the calls of its interface; it reports faults with setState() and builds its
// errors with error()/errorf(), so every message starts with the device's prefix.
#pragma once

#include <fmt/format.h>

#include <atomic>
#include <mutex>
#include <stop_token>
#include <string>
#include <string_view>
#include <type_traits>

#include "drivers/common/device.h"

namespace mvhsi::drivers {

// The part of DeviceBase that does not depend on the interface (compiled once).
class DeviceCore {
 public:
  explicit DeviceCore(DeviceInfo info);

  DeviceInfo info() const;
  // What the connected device reports about itself; an empty field keeps the configured value.
  void setIdentity(const std::string& model, const std::string& serial, const std::string& firmware);
  DeviceState state() const { return state_.load(); }
  // Tells the observer when the state changes.
  void setState(DeviceState state, std::string_view reason = {});
  void setObserver(StateObserver observer);
  TransportStatistics transportStatistics() const;
  void countTransport(const std::string& counter, int64_t delta);
  PropertySet& properties() { return properties_; }
  const PropertySet& properties() const { return properties_; }

  // "ccd (sim)": the prefix of every error message of this device.
  const std::string& who() const { return who_; }

  // Status with code and "<who>: <message>".
  Status error(absl::StatusCode code, std::string_view message) const;
  template <typename... Args>
  Status errorf(absl::StatusCode code, fmt::format_string<Args...> f, Args&&... args) const {
    return error(code, fmt::format(f, std::forward<Args>(args)...));
  }

  // OK in Ready or Busy. Closed/Error: FailedPrecondition ("open it first" / "reopen it");
  // Disconnected: Unavailable ("check its cable and power, then reopen it").
  Status requireOpen() const;

 private:
  DeviceInfo info_;  // mutex_ (id, kind and backend never change)
  std::string who_;
  std::atomic<DeviceState> state_{DeviceState::Closed};
  PropertySet properties_;
  mutable std::mutex mutex_;
  StateObserver observer_;         // mutex_
  TransportStatistics transport_;  // mutex_
};

template <class Interface>
class DeviceBase : public Interface {
  static_assert(std::is_base_of_v<Device, Interface>, "DeviceBase<I>: I must be a device interface");

 public:
  DeviceInfo info() const final { return core_.info(); }
  DeviceState state() const final { return core_.state(); }

  // Idempotent while Ready or Busy; otherwise doOpen(), and Ready when it succeeds (on failure the state
  // stays what it was, so a disconnected device still reads Disconnected).
  Status open() final {
    std::lock_guard lock(lifecycle_);
    if (isOpen()) return OkStatus();
    std::stop_token cancel;
    {
      std::lock_guard source(cancel_mutex_);
      cancel = cancel_open_.get_token();
    }
    MVHSI_RETURN_IF_ERROR(doOpen(cancel));
    core_.setState(DeviceState::Ready);
    return OkStatus();
  }
  // Cuts an open() in progress short (its doOpen sees the stop request), then doClose() and Closed.
  void close() noexcept final {
    {
      std::lock_guard source(cancel_mutex_);
      cancel_open_.request_stop();
    }
    std::lock_guard lock(lifecycle_);
    doClose();
    core_.setState(DeviceState::Closed);
    std::lock_guard source(cancel_mutex_);
    cancel_open_ = std::stop_source();
  }

  PropertySet& properties() final { return core_.properties(); }
  const PropertySet& properties() const final { return core_.properties(); }
  void setStateObserver(StateObserver observer) final { core_.setObserver(std::move(observer)); }
  TransportStatistics transportStatistics() const final { return core_.transportStatistics(); }

 protected:
  explicit DeviceBase(DeviceInfo info) : core_(std::move(info)) {}

  // Connects and initialises the device (from Closed, Error or Disconnected). A slow initialisation watches
  // `cancel` (close() requests it) and returns Aborted. Must not call open()/close().
  virtual Status doOpen(std::stop_token cancel) = 0;
  // Leaves the hardware safe (light off, acquisition stopped) and releases it. On a Disconnected device it
  // only releases its handles: nothing answers, so it must not wait for an answer. Must not call
  // open()/close(). A final backend calls close() from its destructor: the base cannot reach doClose() from
  // its own.
  virtual void doClose() noexcept = 0;

  bool isOpen() const { return state() == DeviceState::Ready || state() == DeviceState::Busy; }
  // A fault (Error, Disconnected) or its end; `reason` goes to the observer.
  void setState(DeviceState state, std::string_view reason = {}) { core_.setState(state, reason); }
  void setIdentity(const std::string& model, const std::string& serial, const std::string& firmware) {
    core_.setIdentity(model, serial, firmware);
  }
  // Adds `delta` to a transport counter ("frames", "timeouts", …).
  void countTransport(const std::string& counter, int64_t delta = 1) { core_.countTransport(counter, delta); }
  const std::string& who() const { return core_.who(); }
  Status error(absl::StatusCode code, std::string_view message) const { return core_.error(code, message); }
  template <typename... Args>
  Status errorf(absl::StatusCode code, fmt::format_string<Args...> f, Args&&... args) const {
    return core_.errorf(code, f, std::forward<Args>(args)...);
  }
  Status requireOpen() const { return core_.requireOpen(); }
  const DeviceCore& core() const { return core_; }

 private:
  DeviceCore core_;
  std::mutex lifecycle_;  // one open()/close() at a time
  std::mutex cancel_mutex_;
  std::stop_source cancel_open_;  // cancel_mutex_
};

}  // namespace mvhsi::drivers
