// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "download.h"
#include "protocol_follow.h"
#include "protocol_report.h"

namespace mvhsi::ctl {

namespace {

namespace fs = std::filesystem;

// Every document of the run (a running run's stream ends with its stop, so this waits for it).
std::vector<nlohmann::json> runDocuments(const Session& s, const std::string& run_id) {
  Client c = s.connect();
  v1::WatchRunRequest req;
  req.set_run_id(run_id);
  auto ctx = c.context(true);
  auto reader = c.protocols->WatchRun(ctx.get(), req);
  std::vector<nlohmann::json> docs;
  v1::RunDocument d;
  while (reader->Read(&d)) docs.push_back(nlohmann::json::parse(d.json(), nullptr, false));
  const grpc::Status st = reader->Finish();
  if (!st.ok()) exitWith(reportError(st, s.globals.server));
  return docs;
}

// The downloads' directory, removed however the command ends (an RPC error ends it by an exception).
struct ScratchDir {
  fs::path path;
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

constexpr const char* kSurfacePath = "processed/surface_oximetry.ply";

// Downloads each planned capture's fused surface into `scratch` and keeps what the report needs (the mesh
// only for the snapshots' captures). A surface that is missing, fails its checksum or does not parse is left
// out with a note on stderr: the report covers the rest.
SurfaceMap downloadSurfaces(const Session& s, const SurfacePlan& plan, const fs::path& scratch) {
  SurfaceMap out;
  if (plan.captures.empty()) return out;
  Client c = s.connect();
  for (const SurfaceCapture& sc : plan.captures) {
    v1::GetCaptureRequest req;
    req.set_id(sc.capture_id);
    v1::Capture capture;
    auto ctx = c.context();
    const grpc::Status st = c.captures->GetCapture(ctx.get(), req, &capture);
    if (!st.ok()) exitWith(reportError(st, s.globals.server));
    const auto f = std::find_if(capture.files().begin(), capture.files().end(),
                                [](const v1::FileInfo& fi) { return fi.path() == kSurfacePath; });
    if (f == capture.files().end()) {
      std::cerr << "mvhsictl: capture " << sc.capture_id << " lists no " << kSurfacePath << "; left out\n";
      continue;
    }
    const fs::path local = scratch / (sc.capture_id + ".ply");
    if (!fetchFile(s, c, sc.capture_id, *f, local).ok) {
      std::cerr << "mvhsictl: " << sc.capture_id << "/" << kSurfacePath << " failed verification; left out\n";
      continue;
    }
    const bool keep_mesh = std::any_of(plan.snapshots.begin(), plan.snapshots.end(), [&](const Snapshot& sn) {
      return sn.capture.capture_id == sc.capture_id;
    });
    auto surface = [&]() -> StatusOr<CaptureSurface> {
      MVHSI_ASSIGN_OR_RETURN(io::PlyData ply, io::readPly(local));
      return captureSurface(std::move(ply), keep_mesh);
    }();
    std::error_code ec;
    fs::remove(local, ec);
    if (!surface.ok()) {
      std::cerr << "mvhsictl: " << sc.capture_id << "/" << kSurfacePath << ": " << surface.status().message()
                << "; left out\n";
      continue;
    }
    out.emplace(sc.capture_id, *std::move(surface));
  }
  return out;
}

void writeText(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".part";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out.flush()) {
      std::cerr << "mvhsictl: cannot write " << path.string() << "\n";
      exitWith(kExitUsage);
    }
  }
  fs::rename(tmp, path);
}

}  // namespace

// `mvhsictl protocol report RUN --out DIR`: DIR/index.html (self-contained), DIR/kinetics.json, DIR/sto2.svg;
// with 3-D surfaces also DIR/snapshot_*.png and DIR/vertex_kinetics.ply.
void register_protocol_report(CLI::App& app, Session& s) {
  CLI::App* protocol = protocolCommand(app);
  auto* cmd =
      protocol->add_subcommand("report", "Write a run's report: DIR/index.html, kinetics.json, sto2.svg");
  auto run = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("run", *run, "Run id")->required();
  cmd->add_option("--out", *out, "Directory to write into (created)")->required();
  cmd->callback([&s, run, out] {
    std::error_code ec;
    fs::create_directories(*out, ec);
    if (ec) {
      std::cerr << "mvhsictl: cannot create " << *out << ": " << ec.message() << "\n";
      exitWith(kExitUsage);
    }
    const std::vector<nlohmann::json> documents = runDocuments(s, *run);
    SurfaceMap surfaces;
    {
      const ScratchDir scratch{fs::path(*out) / ".surfaces"};
      surfaces = downloadSurfaces(s, runSurfacePlan(documents), scratch.path);
    }
    const RunReport report = buildRunReport(documents, surfaces);
    writeText(fs::path(*out) / "kinetics.json", report.kinetics.dump(2) + "\n");
    writeText(fs::path(*out) / "sto2.svg", report.svg);
    for (const auto& [name, png] : report.pngs) writeText(fs::path(*out) / name, png);
    if (report.vertex_kinetics) {
      const Status st = io::writePly(fs::path(*out) / "vertex_kinetics.ply", *report.vertex_kinetics);
      if (!st.ok()) {
        std::cerr << "mvhsictl: " << st.message() << "\n";
        exitWith(kExitUsage);
      }
    }
    writeText(fs::path(*out) / "index.html", report.html);
    if (s.globals.json)
      std::cout << nlohmann::json{{"run_id", *run},
                                  {"index", (fs::path(*out) / "index.html").string()},
                                  {"kinetics", (fs::path(*out) / "kinetics.json").string()}}
                       .dump()
                << "\n";
    else
      std::cout << fmt::format("report of run {}: {}\n", *run, (fs::path(*out) / "index.html").string());
  });
}

}  // namespace mvhsi::ctl
