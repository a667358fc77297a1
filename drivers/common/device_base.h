// TEMPORARY SHIM (not committed): H2's DeviceBase until h2-phase-a lands on main.
#pragma once
#include <mutex>
#include <type_traits>
#include "drivers/common/device_core.h"
namespace mvhsi::drivers {
template <class Interface>
class DeviceBase : public Interface {
  static_assert(std::is_base_of_v<Device, Interface>, "DeviceBase<I>: I must be a device interface");

 public:
  const DeviceInfo& info() const final { return core_.info(); }
  DeviceState state() const final { return core_.state(); }

  // Idempotent while Ready or Busy; otherwise doOpen(), and Ready when it succeeds (on failure the state
  // stays what it was, so a disconnected device still reads Disconnected).
  Status open() final {
    std::lock_guard lock(lifecycle_);
    if (isOpen()) return OkStatus();
    MVHSI_RETURN_IF_ERROR(doOpen());
    core_.setState(DeviceState::Ready);
    return OkStatus();
  }
  // doClose(), then Closed.
  void close() noexcept final {
    std::lock_guard lock(lifecycle_);
    doClose();
    core_.setState(DeviceState::Closed);
  }

  PropertySet& properties() final { return core_.properties(); }
  const PropertySet& properties() const final { return core_.properties(); }

 protected:
  explicit DeviceBase(DeviceInfo info) : core_(std::move(info)) {}

  // Connects and initialises the device (from Closed, Error or Disconnected). Must not call open()/close().
  virtual Status doOpen() = 0;
  // Leaves the hardware safe (light off, acquisition stopped) and releases it. Must not call open()/close().
  // A final backend calls close() from its destructor: the base cannot reach doClose() from its own.
  virtual void doClose() noexcept = 0;

  bool isOpen() const { return state() == DeviceState::Ready || state() == DeviceState::Busy; }
  void setState(DeviceState state) { core_.setState(state); }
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
};

}  // namespace mvhsi::drivers
