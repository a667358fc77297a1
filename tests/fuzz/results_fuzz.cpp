// SPDX-License-Identifier: Apache-2.0
// The processing outputs' indexes (docs/capture-format.md): processed/results.json (parseResults) and
// processed/files.json (parseProcessedFiles). Both are JSON the daemon reads back from a child process, so
// one corpus serves both.
#include "core/capture/processed_files.h"
#include "core/capture/results.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto text = mvhsi::fuzz::asText(data, size);
  (void)mvhsi::capture::parseResults(text, "results.json");
  (void)mvhsi::capture::parseProcessedFiles(text, "files.json");
  return 0;
}
