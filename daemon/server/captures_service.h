// SPDX-License-Identifier: Apache-2.0
// mvhsi.v1.Captures: start, watch, abort, query, download, delete and reprocess captures, cancel processing.
// Requests are converted and handed to the controller (what runs) or the capture query (what is stored).
#pragma once

#include "daemon/controller/capture_controller.h"
#include "daemon/controller/capture_query.h"
#include "daemon/server/stream_limits.h"
#include "mvhsi/v1/captures.grpc.pb.h"

namespace mvhsi::daemon {

class CapturesService final : public ::mvhsi::v1::Captures::CallbackService {
 public:
  CapturesService(CaptureController& controller, const CaptureQuery& query, const StreamGate& gate)
      : controller_(controller), query_(query), gate_(gate) {}

  grpc::ServerWriteReactor<v1::CaptureEvent>* StartCapture(grpc::CallbackServerContext* ctx,
                                                           const v1::StartCaptureRequest* req) override;
  grpc::ServerWriteReactor<v1::CaptureEvent>* WatchCapture(grpc::CallbackServerContext* ctx,
                                                           const v1::WatchCaptureRequest* req) override;
  grpc::ServerUnaryReactor* AbortCapture(grpc::CallbackServerContext* ctx, const v1::AbortCaptureRequest* req,
                                         v1::AbortCaptureResponse* resp) override;
  grpc::ServerUnaryReactor* GetCapture(grpc::CallbackServerContext* ctx, const v1::GetCaptureRequest* req,
                                       v1::Capture* resp) override;
  grpc::ServerUnaryReactor* ListCaptures(grpc::CallbackServerContext* ctx, const v1::ListCapturesRequest* req,
                                         v1::ListCapturesResponse* resp) override;
  grpc::ServerUnaryReactor* DeleteCapture(grpc::CallbackServerContext* ctx,
                                          const v1::DeleteCaptureRequest* req,
                                          v1::DeleteCaptureResponse* resp) override;
  grpc::ServerWriteReactor<v1::FileChunk>* DownloadFile(grpc::CallbackServerContext* ctx,
                                                        const v1::DownloadFileRequest* req) override;
  grpc::ServerWriteReactor<v1::CaptureEvent>* ProcessCapture(grpc::CallbackServerContext* ctx,
                                                             const v1::ProcessCaptureRequest* req) override;
  grpc::ServerUnaryReactor* CancelProcessing(grpc::CallbackServerContext* ctx,
                                             const v1::CancelProcessingRequest* req,
                                             v1::CancelProcessingResponse* resp) override;
  grpc::ServerUnaryReactor* AcknowledgePrompt(grpc::CallbackServerContext* ctx,
                                              const v1::AcknowledgePromptRequest* req,
                                              v1::AcknowledgePromptResponse* resp) override;

 private:
  CaptureController& controller_;
  const CaptureQuery& query_;
  const StreamGate& gate_;
};

}  // namespace mvhsi::daemon
