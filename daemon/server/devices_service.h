// SPDX-License-Identifier: Apache-2.0
// mvhsi.v1.Devices: list and inspect the rig's devices, set a property (through the controller, which knows
// whether a capture holds the rig).
#pragma once

#include "daemon/controller/capture_controller.h"
#include "daemon/devices/device_manager.h"
#include "daemon/server/stream_limits.h"
#include "mvhsi/v1/devices.grpc.pb.h"

namespace mvhsi::daemon {

class DevicesService final : public ::mvhsi::v1::Devices::CallbackService {
 public:
  DevicesService(DeviceManager& devices, CaptureController& controller, const StreamGate& gate)
      : devices_(devices), controller_(controller), gate_(gate) {}

  grpc::ServerUnaryReactor* ListDevices(grpc::CallbackServerContext* ctx, const v1::ListDevicesRequest* req,
                                        v1::ListDevicesResponse* resp) override;
  grpc::ServerUnaryReactor* GetDevice(grpc::CallbackServerContext* ctx, const v1::GetDeviceRequest* req,
                                      v1::Device* resp) override;
  grpc::ServerUnaryReactor* SetProperty(grpc::CallbackServerContext* ctx, const v1::SetPropertyRequest* req,
                                        v1::SetPropertyResponse* resp) override;
  grpc::ServerWriteReactor<v1::DeviceEvent>* WatchDevices(grpc::CallbackServerContext* ctx,
                                                          const v1::WatchDevicesRequest* req) override;

 private:
  DeviceManager& devices_;
  CaptureController& controller_;
  const StreamGate& gate_;
};

}  // namespace mvhsi::daemon
