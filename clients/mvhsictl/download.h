// SPDX-License-Identifier: Apache-2.0
// Downloading one file of a capture (DownloadFile) or of a protocol run (DownloadRunFile), SHA-256 checked
// against what the daemon lists.
#pragma once

#include <filesystem>
#include <string>

#include "session.h"

namespace mvhsi::ctl {

struct Fetched {
  std::string sha256;  // of what arrived
  bool ok = false;     // matches the expected checksum and the file is not marked corrupt
};

// Writes the chunks of `reader` to `out` (through `out.part`; a mismatch with `expected`, or with the
// checksum a chunk carries, is kept as `out.bad`; `known_corrupt` fails it whatever arrives). An RPC error
// ends the command with exit 1.
Fetched receiveFile(const Session& s, grpc::ClientReader<v1::FileChunk>& reader, std::string expected,
                    bool known_corrupt, const std::filesystem::path& out);

// Downloads one file of capture `id` to `out` (receiveFile).
Fetched fetchFile(const Session& s, Client& c, const std::string& id, const v1::FileInfo& f,
                  const std::filesystem::path& out);

}  // namespace mvhsi::ctl
