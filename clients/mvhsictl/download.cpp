// SPDX-License-Identifier: Apache-2.0
#include "download.h"

#include <fstream>

#include "sha256.h"

namespace mvhsi::ctl {

namespace fs = std::filesystem;

Fetched receiveFile(const Session& s, grpc::ClientReader<v1::FileChunk>& reader, std::string expected,
                    bool known_corrupt, const fs::path& out) {
  std::error_code ec;
  fs::create_directories(out.parent_path(), ec);
  const fs::path part = out.string() + ".part";
  std::ofstream os(part, std::ios::binary | std::ios::trunc);
  Sha256 h;
  v1::FileChunk chunk;
  while (reader.Read(&chunk)) {
    if (!chunk.sha256().empty()) expected = chunk.sha256();
    os.write(chunk.data().data(), std::streamsize(chunk.data().size()));
    h.update(chunk.data());
  }
  os.close();
  const grpc::Status st = reader.Finish();
  if (!st.ok()) {
    fs::remove(part, ec);
    exitWith(reportError(st, s.globals.server));
  }
  Fetched r{h.hex(), false};
  r.ok = r.sha256 == expected && !known_corrupt;
  fs::rename(part, r.ok ? out : fs::path(out.string() + ".bad"), ec);
  return r;
}

Fetched fetchFile(const Session& s, Client& c, const std::string& id, const v1::FileInfo& f,
                  const fs::path& out) {
  v1::DownloadFileRequest req;
  req.set_capture_id(id);
  req.set_path(f.path());
  auto ctx = c.context(true);
  auto reader = c.captures->DownloadFile(ctx.get(), req);
  return receiveFile(s, *reader, f.sha256(), f.corrupt(), out);
}

}  // namespace mvhsi::ctl
