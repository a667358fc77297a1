// SPDX-License-Identifier: Apache-2.0
// Stored CCD → centre-view transforms (core/registration/registration.h, loadRegistration): the JSON form
// mvhsi writes and the OpenCV YAML form a rig calibration carries.
#include "core/registration/registration.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = mvhsi::fuzz::writeScratch("registration.reg", mvhsi::fuzz::asText(data, size));
  (void)mvhsi::registration::loadRegistration(path);
  return 0;
}
