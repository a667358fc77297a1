// SPDX-License-Identifier: Apache-2.0
#include "daemon/protocol/protocol_library.h"

namespace mvhsi::daemon::protocol {

namespace detail {
struct ProtocolBlob {
  const char* file;
  const char* text;
};
const ProtocolBlob* protocolBlobs(size_t* count);
}  // namespace detail

StatusOr<std::vector<Protocol>> shippedProtocols() {
  size_t n = 0;
  const detail::ProtocolBlob* blobs = detail::protocolBlobs(&n);
  std::vector<Protocol> out;
  for (size_t i = 0; i < n; ++i) {
    auto p = parseProtocol(blobs[i].text, blobs[i].file);
    if (!p.ok()) return absl::InternalError("shipped protocol " + std::string(p.status().message()));
    out.push_back(std::move(*p));
  }
  return out;
}

StatusOr<Protocol> shippedProtocol(const std::string& name) {
  MVHSI_ASSIGN_OR_RETURN(auto all, shippedProtocols());
  std::string names;
  for (Protocol& p : all) {
    if (p.name == name) return std::move(p);
    names += (names.empty() ? "" : ", ") + p.name;
  }
  return absl::NotFoundError(fmt::format(
      "no shipped protocol '{}' (shipped: {}); or give a protocol file (mvhsictl protocol run FILE)", name,
      names));
}

}  // namespace mvhsi::daemon::protocol
