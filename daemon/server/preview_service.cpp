// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/preview_service.h"

#include "daemon/server/conversions.h"
#include "daemon/server/streams.h"

namespace mvhsi::daemon {

grpc::ServerWriteReactor<v1::PreviewFrame>* PreviewService::StreamPreview(grpc::CallbackServerContext* ctx,
                                                                          const v1::PreviewRequest* req) {
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::PreviewFrame>(toGrpc(slot.status()));
  auto* stream = new PreviewStream(hub_, fromProto(req->source()), *req, config_);
  stream->holdSlot(std::move(*slot));
  return stream;
}

}  // namespace mvhsi::daemon
