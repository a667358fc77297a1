// SPDX-License-Identifier: Apache-2.0
// PLY meshes and point clouds (core/io/ply.h): readPly takes a path, so the input goes through a scratch
// file. An accepted file must also pass validatePly's consistency checks without crashing.
#include "core/io/ply.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = mvhsi::fuzz::writeScratch("input.ply", mvhsi::fuzz::asText(data, size));
  auto ply = mvhsi::io::readPly(path);
  if (ply.ok()) (void)mvhsi::io::validatePly(*ply);
  return 0;
}
