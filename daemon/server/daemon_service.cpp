// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/daemon_service.h"

#include <cmath>

#include "daemon/server/conversions.h"
#include "daemon/server/unary.h"

namespace mvhsi::daemon {

grpc::ServerUnaryReactor* DaemonService::GetStatus(grpc::CallbackServerContext* ctx,
                                                   const v1::GetStatusRequest*, v1::DaemonStatus* resp) {
  *resp = toProto(reporter_.report());
  return finishUnary(ctx, OkStatus());
}

grpc::ServerWriteReactor<v1::DaemonStatus>* DaemonService::WatchStatus(grpc::CallbackServerContext*,
                                                                       const v1::WatchStatusRequest* req) {
  if (!std::isfinite(req->interval_s()) || req->interval_s() < 0)
    return new RejectedStream<v1::DaemonStatus>(toGrpc(absl::InvalidArgumentError(
        fmt::format("interval_s: {} is not an interval (≥ 0.1 s, or 0 for 1 s)", req->interval_s()))));
  return new StatusStream(broadcaster_, req->interval_s(), broadcaster_.build());
}

}  // namespace mvhsi::daemon
