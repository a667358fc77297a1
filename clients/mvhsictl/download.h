// SPDX-License-Identifier: Apache-2.0
// Downloading one file of a capture over DownloadFile, SHA-256 checked against what the daemon lists.
#pragma once

#include <filesystem>
#include <string>

#include "session.h"

namespace mvhsi::ctl {

struct Fetched {
  std::string sha256;  // of what arrived
  bool ok = false;     // matches the expected checksum and the file is not marked corrupt
};

// Downloads one file to `out` (through `out.part`; a mismatch is kept as `out.bad`). An RPC error ends the
// command with exit 1.
Fetched fetchFile(const Session& s, Client& c, const std::string& id, const v1::FileInfo& f,
                  const std::filesystem::path& out);

}  // namespace mvhsi::ctl
