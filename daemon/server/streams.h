// SPDX-License-Identifier: Apache-2.0
// The server-streaming reactors (gRPC callback API): capture events, file downloads, preview frames and
// status. Each guards its own state with a mutex, since producers (event hub, preview hub, status
// broadcaster) call in from their threads while gRPC calls OnWriteDone/OnCancel from its own; each deletes
// itself in OnDone.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "daemon/controller/event_hub.h"
#include "daemon/preview/preview_hub.h"
#include "daemon/server/conversions.h"
#include "daemon/server/queued_stream.h"
#include "daemon/server/stream_limits.h"

namespace mvhsi::daemon {

// A stream that ends at once with `status` (the request was refused). Streaming handlers ask the stream gate
// first and hand the slot it grants to the stream they create (held until the stream is deleted).
template <typename Message>
class RejectedStream final : public grpc::ServerWriteReactor<Message> {
 public:
  explicit RejectedStream(const grpc::Status& status) { this->Finish(status); }
  void OnDone() override { delete this; }
};

// One capture's events; ends after CAPTURE_FINISHED (or PROCESSING_FINISHED when it includes processing)
// with the outcome's status code. The handler ends its part with attach(), reject() or finalOnly().
class EventStream final : public QueuedStream<pb::CaptureEvent> {
 public:
  EventStream(EventHub& hub, bool include_processing) : hub_(hub), include_processing_(include_processing) {}

  EventHub::Callback callback();
  // A capture the hub has no events of: its final events, then the end as the last of them says.
  void finalOnly(const std::vector<DaemonEvent>& events);

 private:
  void onEvent(const DaemonEvent& e);
  void unsubscribe(uint64_t token) override { hub_.unsubscribe(token); }

  EventHub& hub_;
  bool include_processing_;
};

// A file in 1 MiB chunks from `offset`; the first chunk carries the expected SHA-256.
class FileStream final : public grpc::ServerWriteReactor<pb::FileChunk>, public HoldsStreamSlot {
 public:
  FileStream(std::filesystem::path path, uint64_t offset, std::string sha256);
  void OnWriteDone(bool ok) override;
  void OnDone() override { delete this; }

 private:
  void next(bool first);

  std::filesystem::path path_;
  std::string sha_;
  std::ifstream in_;
  uint64_t total_ = 0, offset_ = 0;
  pb::FileChunk chunk_;
};

// Preview frames at most at the requested rate; a slow client gets the newest frame, not a backlog.
class PreviewStream final : public grpc::ServerWriteReactor<pb::PreviewFrame>, public HoldsStreamSlot {
 public:
  PreviewStream(PreviewHub& hub, const PreviewOptions& options, int jpeg_quality);
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  void onFrame(std::shared_ptr<const PreviewImage> img);
  void send(std::shared_ptr<const PreviewImage> img);  // mutex_ held
  void end(const grpc::Status& st);                    // mutex_ held

  PreviewHub& hub_;
  int max_frames_;
  int max_side_;
  bool png_;
  int quality_;
  std::chrono::duration<double> min_interval_{0.2};
  uint64_t token_ = 0;
  std::mutex mutex_;
  bool writing_ = false, finished_ = false;
  int sent_ = 0;
  std::chrono::steady_clock::time_point last_{};
  std::shared_ptr<const PreviewImage> pending_;
  pb::PreviewFrame frame_;
};

class StatusStream;

// One thread builds the status at most every 100 ms and hands it to every WatchStatus stream whose interval
// has passed or that has not seen the change yet. Its heartbeat feeds the systemd watchdog.
class StatusBroadcaster {
 public:
  explicit StatusBroadcaster(std::function<pb::DaemonStatus()> build);
  ~StatusBroadcaster() { stop(); }
  // Ends every stream (UNAVAILABLE) and the thread.
  void stop();
  void add(StatusStream* s);
  void remove(StatusStream* s);
  pb::DaemonStatus build() const { return build_(); }
  double heartbeatAgeS() const;

 private:
  void loop(std::stop_token st);

  std::function<pb::DaemonStatus()> build_;
  std::mutex mutex_;
  std::condition_variable_any cv_;
  std::set<StatusStream*> streams_;
  std::atomic<int64_t> heartbeat_{0};
  std::jthread thread_;
};

class StatusStream final : public grpc::ServerWriteReactor<pb::DaemonStatus>, public HoldsStreamSlot {
 public:
  StatusStream(StatusBroadcaster& b, double interval_s, pb::DaemonStatus first);
  // From the broadcaster thread.
  void offer(const pb::DaemonStatus& s, const std::string& fingerprint);
  void shutdown();
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  void send(pb::DaemonStatus s);     // mutex_ held
  void end(const grpc::Status& st);  // mutex_ held

  StatusBroadcaster& b_;
  std::chrono::duration<double> interval_;
  std::mutex mutex_;
  bool writing_ = false, finished_ = false;
  pb::DaemonStatus current_;
  std::optional<pb::DaemonStatus> pending_;
  std::string last_fingerprint_;
  std::chrono::steady_clock::time_point last_sent_{};
};

}  // namespace mvhsi::daemon
