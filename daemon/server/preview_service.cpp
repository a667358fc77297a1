// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/preview_service.h"

#include "daemon/server/conversions.h"
#include "daemon/server/streams.h"

namespace mvhsi::daemon {

grpc::ServerWriteReactor<v1::PreviewFrame>* PreviewService::StreamPreview(grpc::CallbackServerContext* ctx,
                                                                          const v1::PreviewRequest* req) {
  auto options = fromProto(*req, config_);
  if (!options.ok()) return new RejectedStream<v1::PreviewFrame>(toGrpc(options.status()));
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::PreviewFrame>(toGrpc(slot.status()));
  auto* stream = new PreviewStream(hub_, *options, config_.jpeg_quality);
  stream->holdSlot(std::move(*slot));
  return stream;
}

}  // namespace mvhsi::daemon
