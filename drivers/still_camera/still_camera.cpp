// SPDX-License-Identifier: Apache-2.0
#include "drivers/still_camera/still_camera.h"

namespace mvhsi::drivers {

StatusOr<StillImage> StillCamera::capture(std::stop_token cancel) {
  MVHSI_RETURN_IF_ERROR(expose(std::move(cancel)));
  return download();
}

}  // namespace mvhsi::drivers
