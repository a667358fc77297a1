// SPDX-License-Identifier: Apache-2.0
// ENVI headers (.hdr, core/spectral/envi.h): parseEnviHeader on the text as given.
#include "core/spectral/envi.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)mvhsi::spectral::parseEnviHeader(mvhsi::fuzz::asText(data, size), "fuzz.hdr");
  return 0;
}
