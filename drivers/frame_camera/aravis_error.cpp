// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/aravis_error.h"

#include <arv.h>
#include <fmt/format.h>

namespace mvhsi::drivers::aravis {

namespace {
using Code = absl::StatusCode;

Code deviceErrorCode(int code) {
  switch (code) {
    case ARV_DEVICE_ERROR_TIMEOUT:
    case ARV_DEVICE_ERROR_NOT_CONNECTED:
    case ARV_DEVICE_ERROR_TRANSFER_ERROR:
    case ARV_DEVICE_ERROR_NOT_CONTROLLER:
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_BUSY:
      return Code::kUnavailable;
    case ARV_DEVICE_ERROR_NOT_FOUND:
    case ARV_DEVICE_ERROR_FEATURE_NOT_FOUND:
      return Code::kNotFound;
    case ARV_DEVICE_ERROR_WRONG_FEATURE:
    case ARV_DEVICE_ERROR_INVALID_PARAMETER:
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_INVALID_PARAMETER:
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_INVALID_ADDRESS:
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_BAD_ALIGNMENT:
      return Code::kInvalidArgument;
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_WRITE_PROTECT:
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_ACCESS_DENIED:
      return Code::kFailedPrecondition;
    case ARV_DEVICE_ERROR_NO_STREAM_CHANNEL:
    case ARV_DEVICE_ERROR_GENICAM_NOT_FOUND:
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_NOT_IMPLEMENTED:
      return Code::kUnimplemented;
    default:
      return Code::kUnknown;
  }
}

Code genicamErrorCode(int code) {
  switch (code) {
    case ARV_GC_ERROR_OUT_OF_RANGE:
      return Code::kOutOfRange;
    case ARV_GC_ERROR_NODE_NOT_FOUND:
    case ARV_GC_ERROR_PROPERTY_NOT_DEFINED:
      return Code::kNotFound;
    case ARV_GC_ERROR_ENUM_ENTRY_NOT_FOUND:
    case ARV_GC_ERROR_INVALID_LENGTH:
    case ARV_GC_ERROR_SET_FROM_STRING_UNDEFINED:
      return Code::kInvalidArgument;
    case ARV_GC_ERROR_READ_ONLY:
      return Code::kFailedPrecondition;
    default:
      return Code::kInternal;
  }
}
}  // namespace

absl::StatusCode statusCodeOf(const GError* error) {
  if (error == nullptr) return Code::kOk;
  if (error->domain == ARV_DEVICE_ERROR) return deviceErrorCode(error->code);
  if (error->domain == ARV_GC_ERROR) return genicamErrorCode(error->code);
  if (error->domain == G_IO_ERROR) return Code::kUnavailable;
  return Code::kUnknown;
}

bool meansDisconnected(const GError* error) {
  if (error == nullptr) return false;
  if (error->domain == G_IO_ERROR) return true;
  return error->domain == ARV_DEVICE_ERROR &&
         (error->code == ARV_DEVICE_ERROR_TIMEOUT || error->code == ARV_DEVICE_ERROR_NOT_CONNECTED ||
          error->code == ARV_DEVICE_ERROR_TRANSFER_ERROR);
}

Status statusFrom(const GErrorSlot& error, std::string_view context) {
  if (!error) return OkStatus();
  return Status(statusCodeOf(error.get()), fmt::format("{}: {}", context, error.message()));
}

}  // namespace mvhsi::drivers::aravis
