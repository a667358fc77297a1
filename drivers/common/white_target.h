// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <stop_token>

#include "core/base/status.h"

namespace mvhsi::drivers {

// What lies under the mirror tube: the subject, or the white reference tile (Spectralon-like, ~99 % diffuse
// reflectance) for white-reference frames.
enum class Target { Scene, WhiteReference };

// The rig's white-reference role: puts the white tile under the tube or takes it away. A simulated rig fills
// it with its SimWorld; a real rig with a motorised tile, or with the operator who places it by hand.
class WhiteTarget {
 public:
  virtual ~WhiteTarget() = default;
  // Returns once `target` is in place; Aborted on `cancel`.
  virtual Status place(Target target, std::stop_token cancel = {}) = 0;
};

}  // namespace mvhsi::drivers
