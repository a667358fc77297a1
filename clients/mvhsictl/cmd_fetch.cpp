// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include <filesystem>
#include <fstream>

#include "download.h"

namespace mvhsi::ctl {

namespace {

namespace fs = std::filesystem;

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
