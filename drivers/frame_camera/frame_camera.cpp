// SPDX-License-Identifier: Apache-2.0
#include "drivers/frame_camera/frame_camera.h"

namespace mvhsi::drivers {

StatusOr<Frame> FrameCamera::snap(std::chrono::nanoseconds timeout, std::stop_token cancel) {
  FrameSettings s = settings();
  if (s.trigger != TriggerMode::Software) {
    s.trigger = TriggerMode::Software;
    MVHSI_ASSIGN_OR_RETURN(s, configure(s));
  }
  MVHSI_RETURN_IF_ERROR(startAcquisition(1));
  Status st = trigger();
  StatusOr<Frame> frame = st.ok() ? waitFrame(timeout, cancel) : StatusOr<Frame>(st);
  // Stop even after an error so the camera is ready for the next snap; the first error wins.
  Status stop = stopAcquisition();
  if (!frame.ok()) return frame.status();
  if (!stop.ok()) return stop;
  return frame;
}

}  // namespace mvhsi::drivers
