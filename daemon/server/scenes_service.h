// SPDX-License-Identifier: Apache-2.0
// mvhsi.v1.Scenes: the simulated rig's scenes (FAILED_PRECONDITION on a real rig). Loading goes through the
// controller, which refuses it while a capture holds the rig.
#pragma once

#include "daemon/controller/capture_controller.h"
#include "daemon/devices/device_manager.h"
#include "mvhsi/v1/scenes.grpc.pb.h"

namespace mvhsi::daemon {

class ScenesService final : public ::mvhsi::v1::Scenes::CallbackService {
 public:
  ScenesService(DeviceManager& devices, CaptureController& controller)
      : devices_(devices), controller_(controller) {}

  grpc::ServerUnaryReactor* ListScenes(grpc::CallbackServerContext* ctx, const v1::ListScenesRequest* req,
                                       v1::ListScenesResponse* resp) override;
  grpc::ServerUnaryReactor* LoadScene(grpc::CallbackServerContext* ctx, const v1::LoadSceneRequest* req,
                                      v1::LoadSceneResponse* resp) override;

 private:
  DeviceManager& devices_;
  CaptureController& controller_;
};

}  // namespace mvhsi::daemon
