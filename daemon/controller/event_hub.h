// SPDX-License-Identifier: Apache-2.0
// Capture and processing events, fanned out to any number of subscribers (gRPC streams). A subscriber to a
// capture first receives the events already published for it (so a stream opened late, or WatchCapture,
// misses nothing), then live ones. Callbacks run under the hub's lock: they must only queue, never block.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/capture/manifest.h"
#include "daemon/devices/device_supervisor.h"
#include "daemon/devices/operator_action.h"
#include "drivers/rig/device_role.h"

namespace mvhsi::daemon {

struct DaemonEvent {
  enum class Type {
    Started,
    StepStarted,
    StepFinished,
    Retrying,
    CaptureFinished,
    ProcessingStarted,
    ProcessingProgress,
    ProcessingFinished,
    DeviceChanged,   // a device was lost, came back, or failed to open
    OperatorPrompt,  // the capture waits for the operator (place the white tile, cap the lens)
  };
  Type type = Type::Started;
  std::string capture_id;
  int step = 0, total_steps = 0;
  std::string step_kind;
  double wavelength_nm = 0, exposure_s = 0;
  std::string message;
  std::optional<capture::FileEntry> file;
  std::string state, error;
  double fraction = 0;
  std::string time;
  std::string stage;
  absl::StatusCode code = absl::StatusCode::kOk;  // *Finished: how a stream that ends here ends
  bool processing_follows = false;                // CaptureFinished: processing events will follow
  uint64_t prompt_id = 0;  // OperatorPrompt: what to acknowledge (message says what to do)
  std::optional<OperatorAction> prompt_action;  // OperatorPrompt: what the operator is asked to do
  // DeviceChanged: which device, its state and the daemon's connection to it now.
  std::optional<drivers::DeviceRole> device{};
  drivers::DeviceState device_state = drivers::DeviceState::Closed;
  Connection connection = Connection::Connected;
};

class EventHub {
 public:
  using Callback = std::function<void(const DaemonEvent&)>;
  // The channel of the daemon's own events (devices); captures use their id.
  static constexpr const char* kDaemonChannel = "";

  enum class Replay { History, None };
  // Replays the history of `capture_id` (unless Replay::None: only what comes next), then delivers live
  // events for it. Returns a token for unsubscribe.
  uint64_t subscribe(const std::string& capture_id, Callback callback, Replay replay = Replay::History);
  void unsubscribe(uint64_t token);
  void publish(const DaemonEvent& event);
  bool hasHistory(const std::string& capture_id) const;
  // A new processing run of `capture_id` is queued: its history keeps the capture's events but drops those
  // of earlier runs, and its CAPTURE_FINISHED now announces processing, so a watcher that arrives later
  // follows this run. `finished` stands in for CAPTURE_FINISHED when the history has none (a capture taken
  // before this daemon started).
  void beginProcessing(const std::string& capture_id, const DaemonEvent& finished);

 private:
  static constexpr size_t kCapturesKept = 32;
  static constexpr size_t kDaemonEventsKept = 64;
  std::vector<DaemonEvent>& historyOf(const std::string& capture_id);  // mutex_ held
  mutable std::mutex mutex_;
  std::map<std::string, std::vector<DaemonEvent>> history_;
  std::deque<std::string> order_;
  struct Sub {
    std::string capture_id;
    Callback callback;
  };
  std::map<uint64_t, Sub> subs_;
  uint64_t next_ = 1;
};

}  // namespace mvhsi::daemon
