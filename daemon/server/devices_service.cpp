// SPDX-License-Identifier: Apache-2.0
#include "daemon/server/devices_service.h"

#include "daemon/server/conversions.h"
#include "daemon/server/device_event_stream.h"
#include "daemon/server/streams.h"
#include "daemon/server/unary.h"

namespace mvhsi::daemon {

grpc::ServerUnaryReactor* DevicesService::ListDevices(grpc::CallbackServerContext* ctx,
                                                      const v1::ListDevicesRequest* req,
                                                      v1::ListDevicesResponse* resp) {
  for (const auto& d : devices_.list(req->with_properties())) toProto(d, resp->add_devices());
  return finishUnary(ctx, OkStatus());
}

grpc::ServerUnaryReactor* DevicesService::GetDevice(grpc::CallbackServerContext* ctx,
                                                    const v1::GetDeviceRequest* req, v1::Device* resp) {
  auto d = devices_.get(req->role());
  if (d.ok()) toProto(*d, resp);
  return finishUnary(ctx, d.status());
}

grpc::ServerUnaryReactor* DevicesService::SetProperty(grpc::CallbackServerContext* ctx,
                                                      const v1::SetPropertyRequest* req,
                                                      v1::SetPropertyResponse* resp) {
  std::optional<drivers::PropertyValue> value;
  if (req->has_value()) value = fromProto(req->value());
  if (!value && req->text().empty())
    return finishUnary(ctx, absl::InvalidArgumentError("SetProperty needs a value or a text"));
  auto p = controller_.setProperty(req->role(), req->name(), value, req->text());
  if (p.ok()) toProto(*p, resp->mutable_property());
  return finishUnary(ctx, p.status());
}

grpc::ServerWriteReactor<v1::DeviceEvent>* DevicesService::WatchDevices(grpc::CallbackServerContext* ctx,
                                                                        const v1::WatchDevicesRequest*) {
  auto slot = gate_.admit(*ctx);
  if (!slot.ok()) return new RejectedStream<v1::DeviceEvent>(toGrpc(slot.status()));
  auto* stream = new DeviceEventStream(controller_.events());
  stream->holdSlot(std::move(*slot));
  stream->start();
  return stream;
}

}  // namespace mvhsi::daemon
