// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/run_stream.h"

#include "daemon/server/run_conversions.h"

namespace mvhsi::daemon {

protocol::ProtocolRunner::DocumentCallback RunDocumentStream::callback() {
  return [this](const protocol::Document& d) { onDocument(d); };
}

void RunDocumentStream::onDocument(const protocol::Document& d) {
  std::lock_guard lock(mutex_);
  if (finished_ || closing_) return;
  queue_.push_back(toProto(d));
  if (d.name == protocol::doc::kStop) closing_ = true;
  pump();
}

void RunDocumentStream::attach(uint64_t token) { release(token); }

void RunDocumentStream::replay(const std::vector<protocol::Document>& docs, uint64_t from_seq) {
  {
    std::lock_guard lock(mutex_);
    for (const auto& d : docs)
      if (d.seq >= from_seq) queue_.push_back(toProto(d));
    closing_ = true;
    pump();
  }
  release(0);
}

void RunDocumentStream::reject(const grpc::Status& status) {
  {
    std::lock_guard lock(mutex_);
    finished_ = true;
    Finish(status);
  }
  release(0);
}

void RunDocumentStream::release(uint64_t token) {
  {
    std::lock_guard lock(mutex_);
    token_ = token;
    released_ = true;
    if (!done_) return;
  }
  destroy();
}

void RunDocumentStream::destroy() {
  if (token_) runner_.unsubscribe(token_);  // waits for a callback in progress
  delete this;
}

void RunDocumentStream::pump() {
  if (writing_ || finished_) return;
  if (!queue_.empty()) {
    current_ = std::move(queue_.front());
    queue_.pop_front();
    writing_ = true;
    StartWrite(&current_);
  } else if (closing_) {
    finished_ = true;
    Finish(grpc::Status::OK);
  }
}

void RunDocumentStream::OnWriteDone(bool ok) {
  std::lock_guard lock(mutex_);
  writing_ = false;
  if (!ok) {
    if (!finished_) {
      finished_ = true;
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
    }
    return;
  }
  pump();
}

void RunDocumentStream::OnCancel() {
  std::lock_guard lock(mutex_);
  if (!finished_) {
    finished_ = true;
    Finish(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
  }
}

void RunDocumentStream::OnDone() {
  {
    std::lock_guard lock(mutex_);
    done_ = true;
    if (!released_) return;
  }
  destroy();
}

}  // namespace mvhsi::daemon
