// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include <filesystem>
#include <fstream>

#include "session.h"
#include "sha256.h"

namespace mvhsi::ctl {

namespace {

namespace fs = std::filesystem;

struct Fetched {
  std::string sha256;  // of what arrived
  bool ok = false;     // matches the expected checksum and the file is not marked corrupt
};

// Downloads one file to `out` (through `out.part`; a mismatch is kept as `out.bad`). An RPC error ends the
// command with exit 1.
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

void fetchCapture(const Session& s, const std::string& id, const std::string& dest) {
  v1::GetCaptureRequest req;
  req.set_id(id);
  const auto capture = call<v1::Capture>(
      s, [&](Client& c, auto* ctx, auto* r) { return c.captures->GetCapture(ctx, req, r); });
  const fs::path root = fs::path(dest) / id;
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec) {
    std::cerr << "mvhsictl: cannot create " << root << ": " << ec.message() << "\n";
    exitWith(kExitRpcError);
  }
  std::ofstream(root / "manifest.json") << capture.manifest_json();
  Client c = s.connect();
  int bad = 0;
  uint64_t total = 0;
  for (const auto& f : capture.files()) {
    const Fetched got = fetchFile(s, c, id, f, root / f.path());
    bad += !got.ok;
    total += f.bytes();
    if (s.globals.json)
      std::cout << fmt::format(R"({{"path":"{}","bytes":{},"sha256":"{}","verified":{}}})", f.path(),
                               f.bytes(), got.sha256, got.ok ? "true" : "false")
                << "\n";
    else
      std::cout << fmt::format("{}  {:<42} {:>10}\n", got.ok ? "ok " : "BAD", f.path(),
                               humanBytes(f.bytes()));
  }
  if (!s.globals.json)
    std::cout << fmt::format(
        "{} files, {} in {}{}\n", capture.files_size(), humanBytes(total), root.string(),
        bad ? fmt::format(" — {} failed verification (.bad)", bad) : ", all checksums verified");
  if (bad) exitWith(kExitIncomplete);
}

}  // namespace

// `mvhsictl fetch ID DEST`: every file into DEST/<id>/, each SHA-256 verified.
void register_fetch(CLI::App& app, Session& s) {
  auto* cmd =
      app.add_subcommand("fetch", "Download a capture's files over gRPC into DEST/<id>/ and verify them");
  auto id = std::make_shared<std::string>();
  auto dest = std::make_shared<std::string>();
  cmd->add_option("id", *id)->required();
  cmd->add_option("dest", *dest)->required();
  cmd->callback([&s, id, dest] { fetchCapture(s, *id, *dest); });
}

}  // namespace mvhsi::ctl
