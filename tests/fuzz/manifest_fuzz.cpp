// SPDX-License-Identifier: Apache-2.0
// Capture manifests (manifest.json, docs/capture-format.md): parseManifest, the one reader the daemon, the
// catalogue's reconciliation and the tools share; an accepted manifest is written back and re-read, since
// the daemon rewrites manifests it read.
#include "core/capture/manifest.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto manifest = mvhsi::capture::parseManifest(mvhsi::fuzz::asText(data, size), "fuzz.json");
  if (!manifest.ok()) return 0;
  (void)mvhsi::capture::parseManifest(manifest->dump(), "fuzz.json (rewritten)");
  return 0;
}
