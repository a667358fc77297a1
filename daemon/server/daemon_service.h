// SPDX-License-Identifier: Apache-2.0
// mvhsi.v1.Daemon: the status, once or as a stream fed by the status broadcaster.
#pragma once

#include "daemon/controller/daemon_status.h"
#include "daemon/server/streams.h"
#include "mvhsi/v1/daemon.grpc.pb.h"

namespace mvhsi::daemon {

class DaemonService final : public ::mvhsi::v1::Daemon::CallbackService {
 public:
  DaemonService(StatusReporter& reporter, StatusBroadcaster& broadcaster, const StreamGate& gate)
      : reporter_(reporter), broadcaster_(broadcaster), gate_(gate) {}

  grpc::ServerUnaryReactor* GetStatus(grpc::CallbackServerContext* ctx, const v1::GetStatusRequest* req,
                                      v1::DaemonStatus* resp) override;
  grpc::ServerWriteReactor<v1::DaemonStatus>* WatchStatus(grpc::CallbackServerContext* ctx,
                                                          const v1::WatchStatusRequest* req) override;

 private:
  StatusReporter& reporter_;
  StatusBroadcaster& broadcaster_;
  const StreamGate& gate_;
};

}  // namespace mvhsi::daemon
