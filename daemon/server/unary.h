// SPDX-License-Identifier: Apache-2.0
// Ends a unary callback RPC with a daemon status.
#pragma once

#include <grpcpp/grpcpp.h>

#include "daemon/server/conversions.h"

namespace mvhsi::daemon {

inline grpc::ServerUnaryReactor* finishUnary(grpc::CallbackServerContext* ctx, const Status& status) {
  auto* reactor = ctx->DefaultReactor();
  reactor->Finish(toGrpc(status));
  return reactor;
}

}  // namespace mvhsi::daemon
