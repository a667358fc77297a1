// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/preview_service.h"

#include "daemon/server/conversions.h"
#include "daemon/server/streams.h"

namespace mvhsi::daemon {

grpc::ServerWriteReactor<v1::PreviewFrame>* PreviewService::StreamPreview(grpc::CallbackServerContext*,
                                                                          const v1::PreviewRequest* req) {
  return new PreviewStream(hub_, fromProto(req->source()), *req, config_);
}

}  // namespace mvhsi::daemon
