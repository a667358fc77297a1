// SPDX-License-Identifier: Apache-2.0
// mvhsi.v1.Preview: live preview frames from the preview hub.
#pragma once

#include "daemon/config/daemon_config.h"
#include "daemon/preview/preview_hub.h"
#include "daemon/server/stream_limits.h"
#include "mvhsi/v1/preview.grpc.pb.h"

namespace mvhsi::daemon {

class PreviewService final : public ::mvhsi::v1::Preview::CallbackService {
 public:
  PreviewService(PreviewHub& hub, PreviewConfig config, const StreamGate& gate)
      : hub_(hub), config_(std::move(config)), gate_(gate) {}

  grpc::ServerWriteReactor<v1::PreviewFrame>* StreamPreview(grpc::CallbackServerContext* ctx,
                                                            const v1::PreviewRequest* req) override;

 private:
  PreviewHub& hub_;
  const PreviewConfig config_;
  const StreamGate& gate_;
};

}  // namespace mvhsi::daemon
