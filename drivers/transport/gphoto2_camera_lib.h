// SPDX-License-Identifier: Apache-2.0
// Gphoto2Library over libgphoto2 2.5: RAII for every handle (Camera*, GPContext*, CameraFile*, CameraWidget*,
// CameraList*, the abilities and port lists), a GPContext per camera whose error text is kept for the
// message, and libgphoto2's GP_ERROR_* codes mapped to Status codes (gpStatus).
#pragma once

#include "drivers/transport/gphoto2_camera.h"

namespace mvhsi::drivers {

class LibGphoto2 final : public Gphoto2Library {
 public:
  StatusOr<std::vector<GpDetected>> autodetect() override;
  StatusOr<std::unique_ptr<Gphoto2Camera>> open(const GpConnection& connection) override;
};

// GP_OK → OK; otherwise a Status whose code follows the GP_ERROR_* value (NOT_SUPPORTED → Unimplemented,
// MODEL_NOT_FOUND / IO_USB_FIND / FILE_NOT_FOUND / DIRECTORY_NOT_FOUND → NotFound, TIMEOUT →
// DeadlineExceeded, CAMERA_BUSY / IO* → Unavailable, CORRUPTED_DATA → DataLoss, BAD_PARAMETERS →
// InvalidArgument, CANCEL → Aborted, NO_SPACE → ResourceExhausted, IO_LOCK / IO_USB_CLAIM →
// FailedPrecondition); the message is
// "`what`: libgphoto2's text for the code" plus `detail` (the context's last error) when not empty.
Status gpStatus(int result, std::string_view what, std::string_view detail = {});

}  // namespace mvhsi::drivers
