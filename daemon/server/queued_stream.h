// SPDX-License-Identifier: Apache-2.0
// The write half every subscription stream shares (capture events, device events, run documents): messages
// arrive from a producer's thread under that producer's lock, so they are only queued here and written one
// at a time as gRPC completes the previous write; the stream ends with a final status after the queue drains,
// or at once when the client goes away or cancels.
//
// The handler that creates a stream ends its part with release() (via attach/reject in the subclasses) and
// until then the stream outlives OnDone, since messages (and the end) may come before the handler knows its
// subscription token. Whichever of release() and OnDone comes last unsubscribes and deletes the stream.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <deque>
#include <mutex>

#include "daemon/server/stream_limits.h"

namespace mvhsi::daemon {

template <typename Message>
class QueuedStream : public grpc::ServerWriteReactor<Message>, public HoldsStreamSlot {
 public:
  // The handler is done with the stream: subscribed with `token` (0: nothing to unsubscribe).
  void attach(uint64_t token) { release(token); }

  // Ends the stream without messages (the request was refused).
  void reject(const grpc::Status& status) {
    {
      std::lock_guard lock(mutex_);
      end(status);
    }
    release(0);
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard lock(mutex_);
    writing_ = false;
    if (!ok) {
      end(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
      return;
    }
    pump();
  }

  void OnCancel() override {
    std::lock_guard lock(mutex_);
    end(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
  }

  void OnDone() override {
    {
      std::lock_guard lock(mutex_);
      done_ = true;
      if (!released_) return;  // release() destroys it
    }
    destroy();
  }

 protected:
  QueuedStream() = default;

  // Ends the producer's subscription; waits for a callback in progress to return. Neither lock held.
  virtual void unsubscribe(uint64_t token) = 0;

  // Whether a producer's message is still wanted. mutex_ held.
  bool accepting() const { return !finished_ && !closing_; }
  // Queues a message and starts writing it when no write is in flight. mutex_ held.
  void push(Message m) {
    queue_.push_back(std::move(m));
    pump();
  }
  // Ends with `status` once the queue has drained. mutex_ held.
  void closeWith(grpc::Status status) {
    closing_ = true;
    final_ = std::move(status);
    pump();
  }

  std::mutex mutex_;

 private:
  void pump() {
    if (writing_ || finished_) return;
    if (!queue_.empty()) {
      current_ = std::move(queue_.front());
      queue_.pop_front();
      writing_ = true;
      this->StartWrite(&current_);
    } else if (closing_) {
      end(final_);
    }
  }

  void end(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    this->Finish(status);
  }

  void release(uint64_t token) {
    {
      std::lock_guard lock(mutex_);
      token_ = token;
      released_ = true;
      if (!done_) return;
    }
    destroy();
  }

  void destroy() {
    if (token_) unsubscribe(token_);
    delete this;
  }

  uint64_t token_ = 0;
  bool released_ = false, done_ = false;
  std::deque<Message> queue_;
  Message current_;
  bool writing_ = false, closing_ = false, finished_ = false;
  grpc::Status final_;
};

}  // namespace mvhsi::daemon
