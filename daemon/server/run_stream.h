// SPDX-License-Identifier: Apache-2.0
// WatchRun: a run's documents as a stream. The active run's come from the runner (those written so far, then
// each as it is written, under the runner's lock: they are only queued); an ended run's are read from disk.
// The stream ends OK after the stop document.
#pragma once

#include <vector>

#include "daemon/protocol/protocol_runner.h"
#include "daemon/server/queued_stream.h"
#include "mvhsi/v1/protocols.pb.h"

namespace mvhsi::daemon {

class RunDocumentStream final : public QueuedStream<::mvhsi::v1::RunDocument> {
 public:
  explicit RunDocumentStream(protocol::ProtocolRunner& runner) : runner_(runner) {}

  protocol::ProtocolRunner::DocumentCallback callback();
  // An ended run: its documents from disk, then the end.
  void replay(const std::vector<protocol::Document>& docs, uint64_t from_seq);

 private:
  void onDocument(const protocol::Document& d);
  void unsubscribe(uint64_t token) override { runner_.unsubscribe(token); }

  protocol::ProtocolRunner& runner_;
};

}  // namespace mvhsi::daemon
