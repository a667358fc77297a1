// SPDX-License-Identifier: Apache-2.0
// How a device asks the operator to do something by hand (switch a lamp, cap a lens) and waits for the
// acknowledgement: injected, so the daemon can route it to its clients and a test can answer it.
#pragma once

#include <chrono>
#include <optional>
#include <stop_token>
#include <string>

#include "core/base/status.h"

namespace mvhsi::drivers {

struct OperatorRequest {
  std::string device_id{};    // "lamp"
  std::string instruction{};  // "Switch the halogen lamp ON, then acknowledge."
};

class OperatorPrompter {
 public:
  virtual ~OperatorPrompter() = default;
  // Shows the request and blocks until the operator acknowledges it (OK), `timeout` passes
  // (DeadlineExceeded; none: as long as it takes), or `cancel` is requested (Aborted). Unavailable if no
  // operator can be reached.
  virtual Status ask(const OperatorRequest& request, std::optional<std::chrono::nanoseconds> timeout,
                     std::stop_token cancel) = 0;
};

}  // namespace mvhsi::drivers
