// SPDX-License-Identifier: Apache-2.0
#include "download.h"

#include <fstream>

#include "sha256.h"

namespace mvhsi::ctl {

namespace fs = std::filesystem;

Fetched fetchFile(const Session& s, Client& c, const std::string& id, const v1::FileInfo& f,
                  const fs::path& out) {
  v1::DownloadFileRequest req;
  req.set_capture_id(id);
  req.set_path(f.path());
  std::error_code ec;
  fs::create_directories(out.parent_path(), ec);
  const fs::path part = out.string() + ".part";
  std::ofstream os(part, std::ios::binary | std::ios::trunc);
  Sha256 h;
  v1::FileChunk chunk;
  std::string expected = f.sha256();
  auto ctx = c.context(true);
  auto reader = c.captures->DownloadFile(ctx.get(), req);
  while (reader->Read(&chunk)) {
    if (!chunk.sha256().empty()) expected = chunk.sha256();
    os.write(chunk.data().data(), std::streamsize(chunk.data().size()));
    h.update(chunk.data());
  }
  os.close();
  const grpc::Status st = reader->Finish();
  if (!st.ok()) {
    fs::remove(part, ec);
    exitWith(reportError(st, s.globals.server));
  }
  Fetched r{h.hex(), false};
  r.ok = r.sha256 == expected && !f.corrupt();
  fs::rename(part, r.ok ? out : fs::path(out.string() + ".bad"), ec);
  return r;
}

}  // namespace mvhsi::ctl
