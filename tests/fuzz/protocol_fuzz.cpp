// SPDX-License-Identifier: Apache-2.0
// Protocol files (mvhsi.protocol/1 YAML, daemon/protocols/*.yaml and user files): parseProtocol, then the
// planning queries a run and `mvhsictl protocol show` make of an accepted protocol.
#include <string>

#include "daemon/protocol/protocol.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(mvhsi::fuzz::asText(data, size));
  auto protocol = mvhsi::daemon::protocol::parseProtocol(text, "fuzz.yaml");
  if (!protocol.ok()) return 0;
  (void)protocol->plannedCaptures();
  (void)protocol->plannedDurationS();
  return 0;
}
