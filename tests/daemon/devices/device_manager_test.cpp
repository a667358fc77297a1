// SPDX-License-Identifier: Apache-2.0
// The device manager keeps devices connected: background opens that do not hold the daemon, reconnection
// with back-off after a device is lost, each change an event, and snapshots that say where each device
// stands.
#include "daemon/devices/device_manager.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "drivers/common/device_base.h"
#include "drivers/rig/rig.h"

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;

// A trigger whose open() fails `failures` times, or blocks until released (a slow initialisation).
class FlakyTrigger final : public drivers::DeviceBase<drivers::Trigger> {
 public:
  struct Control {
    std::atomic<int> failures{0};
    std::atomic<bool> slow{false};
    std::atomic<bool> opening{false};
    std::atomic<int> opens{0};
    std::mutex mutex;
    std::condition_variable_any initialised;  // slow turned false
    void finishInitialising() {
      {
        std::lock_guard lock(mutex);
        slow = false;
      }
      initialised.notify_all();
    }
  };
  explicit FlakyTrigger(Control& c)
      : DeviceBase(
            drivers::DeviceInfo{.id = "trigger", .kind = drivers::DeviceKind::Trigger, .backend = "flaky"}),
        c_(c) {}
  ~FlakyTrigger() override { close(); }
  std::vector<drivers::TriggerLine> lines() const override { return {}; }
  Status setLine(std::string_view, bool) override { return requireOpen(); }
  Status pulse(std::string_view, std::chrono::nanoseconds) override {
    MVHSI_RETURN_IF_ERROR(requireOpen());
    setState(drivers::DeviceState::Disconnected, "chip vanished");
    return error(absl::StatusCode::kUnavailable, "chip vanished");
  }
  StatusOr<std::optional<drivers::EdgeEvent>> waitEdge(std::string_view, std::chrono::nanoseconds,
                                                       std::stop_token) override {
    return std::optional<drivers::EdgeEvent>();
  }

 private:
  Status doOpen(std::stop_token cancel) override {
    ++c_.opens;
    if (c_.slow) {
      c_.opening = true;
      std::unique_lock lock(c_.mutex);
      c_.initialised.wait(lock, cancel, [&] { return !c_.slow.load(); });
      c_.opening = false;
      if (cancel.stop_requested()) return error(absl::StatusCode::kAborted, "initialisation cancelled");
    }
    if (c_.failures > 0) {
      --c_.failures;
      return error(absl::StatusCode::kUnavailable, "no chip at /dev/gpiochip0");
    }
    return OkStatus();
  }
  void doClose() noexcept override {}
  Control& c_;
};

// Waits (in real time, the supervisors run on their own threads) until `done` holds.
template <typename F>
bool eventually(F&& done) {
  for (int i = 0; i < 2000; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(1ms);
  }
  return done();
}

class DeviceManagerTest : public ::testing::Test {
 protected:
  void build(const std::string& devices) {
    drivers::BackendRegistry backends = drivers::builtinBackends();
    backends.add(
        drivers::DeviceKind::Trigger, "flaky",
        [this](drivers::DeviceRole, drivers::ParamReader&,
               const drivers::BackendContext&) -> StatusOr<std::unique_ptr<drivers::Device>> {
          return std::make_unique<FlakyTrigger>(control_);
        },
        false);
    auto root = drivers::parseYaml("simulation: {renderer: synthetic}\ndevices:\n" + devices, "rig.yaml");
    ASSERT_TRUE(root.ok());
    drivers::RigOptions o;
    o.clock = &clock_;
    o.backends = &backends;
    auto rig = drivers::buildRig(*root, "rig.yaml", ".", o);
    ASSERT_TRUE(rig.ok()) << rig.status();
    manager_ = std::make_unique<DeviceManager>(std::move(*rig), clock_, ReconnectPolicy{1s, 8s});
    manager_->setEventListener([this](const DeviceEvent& e) {
      std::lock_guard lock(mutex_);
      events_.push_back(
          fmt::format("{} {}: {}", drivers::toString(e.role), toString(e.connection), e.message));
    });
  }
  ConnectionStatus connection(const std::string& role) { return manager_->get(role)->connection; }
  std::vector<std::string> events() {
    std::lock_guard lock(mutex_);
    return events_;
  }

  VirtualClock clock_;
  FlakyTrigger::Control control_;
  std::unique_ptr<DeviceManager> manager_;
  std::mutex mutex_;
  std::vector<std::string> events_;
};

TEST_F(DeviceManagerTest, ALostDeviceIsReopenedInTheBackgroundAndEachChangeIsAnEvent) {
  build("  ccd: {backend: sim, width: 64, height: 64, zero_latency: true}\n");
  manager_->start();
  ASSERT_TRUE(eventually([&] { return connection("ccd").connection == Connection::Connected; }));
  drivers::FrameCamera* ccd = manager_->rig().ccd();
  ASSERT_TRUE(ccd->properties().set("sim_fault", std::string("disconnect")).ok());
  EXPECT_EQ(ccd->snap(1s).status().code(), absl::StatusCode::kUnavailable);
  // Gone at once (every call Unavailable), back after the first back-off without anyone asking.
  ASSERT_TRUE(eventually([&] { return ccd->state() == drivers::DeviceState::Ready; }));
  EXPECT_TRUE(ccd->snap(1s).ok());
  ASSERT_TRUE(eventually([&] { return events().size() >= 3; }));
  const auto e = events();
  EXPECT_EQ(e[0], "ccd connected: ready");
  EXPECT_THAT(e[1], HasSubstr("ccd lost: ccd (sim): camera vanished"));
  EXPECT_EQ(e[2], "ccd connected: ready");
  const DeviceSnapshot snap = *manager_->get("ccd");
  EXPECT_EQ(snap.info.backend, "sim");
  EXPECT_EQ(snap.connection.connection, Connection::Connected);
  EXPECT_EQ(snap.transport.at("injected_disconnect"), 1);
  EXPECT_GE(snap.transport.at("operations"), 2);
}

TEST_F(DeviceManagerTest, AFailingOpenIsRetriedWithGrowingBackOff) {
  control_.failures = 3;
  build("  trigger: {backend: flaky}\n");
  const auto t0 = clock_.now();
  manager_->start();
  ASSERT_TRUE(eventually([&] { return connection("trigger").connection == Connection::Connected; }));
  EXPECT_EQ(control_.opens, 4);
  // 1 s, 2 s, 4 s between the attempts, on the rig clock.
  EXPECT_GE(clock_.now() - t0, 7s);
  const auto e = events();
  ASSERT_GE(e.size(), 4u);
  EXPECT_THAT(e[0],
              HasSubstr("trigger connecting: trigger (flaky): no chip at /dev/gpiochip0; retrying in 1 s"));
  EXPECT_THAT(e[2], HasSubstr("retrying in 4 s (attempt 4)"));
  EXPECT_EQ(e[3], "trigger connected: ready");
}

TEST_F(DeviceManagerTest, ASlowInitialisationHoldsNothingAndACaptureIsToldToWait) {
  control_.slow = true;
  build("  trigger: {backend: flaky}\n");
  manager_->start();  // returns at once
  ASSERT_TRUE(eventually([&] { return control_.opening.load(); }));
  EXPECT_EQ(connection("trigger").connection, Connection::Connecting);
  drivers::Device& trigger = *manager_->rig().trigger();
  Status st = manager_->rigDevices().reopen(trigger);
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(messageOf(st), HasSubstr("trigger is still initialising"));
  control_.finishInitialising();
  ASSERT_TRUE(eventually([&] { return connection("trigger").connection == Connection::Connected; }));
}

TEST_F(DeviceManagerTest, StoppingCutsASlowInitialisationShort) {
  control_.slow = true;
  build("  trigger: {backend: flaky}\n");
  manager_->start();
  ASSERT_TRUE(eventually([&] { return control_.opening.load(); }));
  manager_.reset();  // the destructor closes the device, which cancels its open
  EXPECT_FALSE(control_.opening);
}

}  // namespace
}  // namespace mvhsi::daemon
