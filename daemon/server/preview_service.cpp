// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/preview_service.h"

#include "daemon/server/conversions.h"
#include "daemon/server/streams.h"

namespace mvhsi::daemon {

grpc::ServerWriteReactor<v1::PreviewFrame>* PreviewService::StreamPreview(grpc::CallbackServerContext*,
                                                                          const v1::PreviewRequest* req) {
  auto options = fromProto(*req, config_);
  if (!options.ok()) return new RejectedStream<v1::PreviewFrame>(toGrpc(options.status()));
  return new PreviewStream(hub_, *options, config_.jpeg_quality);
}

}  // namespace mvhsi::daemon
