// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/run_stream.h"

#include "daemon/server/run_conversions.h"

namespace mvhsi::daemon {

protocol::ProtocolRunner::DocumentCallback RunDocumentStream::callback() {
  return [this](const protocol::Document& d) { onDocument(d); };
}

void RunDocumentStream::onDocument(const protocol::Document& d) {
  std::lock_guard lock(mutex_);
  if (!accepting()) return;
  push(toProto(d));
  if (d.name == protocol::doc::kStop) closeWith(grpc::Status::OK);
}

void RunDocumentStream::replay(const std::vector<protocol::Document>& docs, uint64_t from_seq) {
  {
    std::lock_guard lock(mutex_);
    for (const auto& d : docs)
      if (d.seq >= from_seq) push(toProto(d));
    closeWith(grpc::Status::OK);
  }
  attach(0);
}

}  // namespace mvhsi::daemon
