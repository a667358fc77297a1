// SPDX-License-Identifier: Apache-2.0
// TIFF images (core/io/tiff.h): decodeTiff from bytes, as colour and as data channels, with the tags, and
// the second page (multi-page files: the capture's cubes).
#include "core/io/tiff.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvhsi::io;
  const auto bytes = mvhsi::fuzz::asText(data, size);
  TiffTags tags;
  (void)decodeTiff(bytes, &tags, TiffReadOptions{}, "fuzz.tiff");
  (void)decodeTiff(bytes, nullptr, TiffReadOptions{.page = 1, .channels = TiffChannels::kData}, "fuzz.tiff");
  return 0;
}
