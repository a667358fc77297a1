// SPDX-License-Identifier: Apache-2.0
// WatchRun: a run's documents as a stream (gRPC callback API). The active run's come from the runner (those
// written so far, then each as it is written, under the runner's lock: they are only queued here); an ended
// run's are read from disk. The stream ends OK after the stop document. Like EventStream, the handler ends
// its part with attach() or reject(), and the stream outlives OnDone until it has.
#pragma once

#include <grpcpp/grpcpp.h>

#include <deque>
#include <mutex>

#include "daemon/protocol/protocol_runner.h"
#include "mvhsi/v1/protocols.pb.h"

namespace mvhsi::daemon {

class RunDocumentStream final : public grpc::ServerWriteReactor<::mvhsi::v1::RunDocument> {
 public:
  explicit RunDocumentStream(protocol::ProtocolRunner& runner) : runner_(runner) {}

  protocol::ProtocolRunner::DocumentCallback callback();
  // Subscribed with `token` (0: nothing live to unsubscribe).
  void attach(uint64_t token);
  // An ended run: its documents from disk, then the end.
  void replay(const std::vector<protocol::Document>& docs, uint64_t from_seq);
  void reject(const grpc::Status& status);

  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  void onDocument(const protocol::Document& d);
  void pump();  // mutex_ held
  void release(uint64_t token);
  void destroy();

  protocol::ProtocolRunner& runner_;
  std::mutex mutex_;
  uint64_t token_ = 0;
  bool released_ = false, done_ = false;
  std::deque<::mvhsi::v1::RunDocument> queue_;
  ::mvhsi::v1::RunDocument current_;
  bool writing_ = false, closing_ = false, finished_ = false;
};

}  // namespace mvhsi::daemon
