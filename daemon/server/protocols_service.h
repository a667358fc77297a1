// SPDX-License-Identifier: Apache-2.0
// mvhsi.v1.Protocols: protocol runs (docs/protocols.md). Requests go to the runner (what runs); past runs
// are read from their documents (RunStore). Who asked is the request's `operator`, else the client's peer
// address.
#pragma once

#include "daemon/protocol/protocol_runner.h"
#include "daemon/server/stream_limits.h"
#include "mvhsi/v1/protocols.grpc.pb.h"

namespace mvhsi::daemon {

class ProtocolsService final : public ::mvhsi::v1::Protocols::CallbackService {
 public:
  ProtocolsService(protocol::ProtocolRunner& runner, const StreamGate& gate) : runner_(runner), gate_(gate) {}

  grpc::ServerUnaryReactor* ListProtocols(grpc::CallbackServerContext* ctx,
                                          const v1::ListProtocolsRequest* req,
                                          v1::ListProtocolsResponse* resp) override;
  grpc::ServerUnaryReactor* ValidateProtocol(grpc::CallbackServerContext* ctx,
                                             const v1::ValidateProtocolRequest* req,
                                             v1::ProtocolInfo* resp) override;
  grpc::ServerUnaryReactor* StartRun(grpc::CallbackServerContext* ctx, const v1::StartRunRequest* req,
                                     v1::RunResponse* resp) override;
  grpc::ServerUnaryReactor* PauseRun(grpc::CallbackServerContext* ctx, const v1::RunRequest* req,
                                     v1::RunResponse* resp) override;
  grpc::ServerUnaryReactor* ResumeRun(grpc::CallbackServerContext* ctx, const v1::RunRequest* req,
                                      v1::RunResponse* resp) override;
  grpc::ServerUnaryReactor* StopRun(grpc::CallbackServerContext* ctx, const v1::RunRequest* req,
                                    v1::RunResponse* resp) override;
  grpc::ServerUnaryReactor* AbortRun(grpc::CallbackServerContext* ctx, const v1::RunRequest* req,
                                     v1::RunResponse* resp) override;
  grpc::ServerUnaryReactor* AckPrompt(grpc::CallbackServerContext* ctx, const v1::AckPromptRequest* req,
                                      v1::RunResponse* resp) override;
  grpc::ServerWriteReactor<v1::RunDocument>* WatchRun(grpc::CallbackServerContext* ctx,
                                                      const v1::WatchRunRequest* req) override;
  grpc::ServerUnaryReactor* GetRun(grpc::CallbackServerContext* ctx, const v1::GetRunRequest* req,
                                   v1::RunInfo* resp) override;
  grpc::ServerUnaryReactor* ListRuns(grpc::CallbackServerContext* ctx, const v1::ListRunsRequest* req,
                                     v1::ListRunsResponse* resp) override;
  grpc::ServerWriteReactor<v1::FileChunk>* DownloadRunFile(grpc::CallbackServerContext* ctx,
                                                           const v1::DownloadRunFileRequest* req) override;

 private:
  // The run as clients see it: its documents' summary, the live status when active, its files.
  Status describe(const std::string& run_id, bool with_files, v1::RunInfo* out) const;

  protocol::ProtocolRunner& runner_;
  const StreamGate& gate_;
};

}  // namespace mvhsi::daemon
