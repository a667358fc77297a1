// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include <filesystem>
#include <fstream>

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

// `mvhsictl protocol report RUN --out DIR`: DIR/index.html (self-contained), DIR/kinetics.json, DIR/sto2.svg.
void register_protocol_report(CLI::App& app, Session& s) {
  CLI::App* protocol = protocolCommand(app);
  auto* cmd =
      protocol->add_subcommand("report", "Write a run's report: DIR/index.html, kinetics.json, sto2.svg");
  auto run = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("run", *run, "Run id")->required();
  cmd->add_option("--out", *out, "Directory to write into (created)")->required();
  cmd->callback([&s, run, out] {
    const RunReport report = buildRunReport(runDocuments(s, *run));
    std::error_code ec;
    fs::create_directories(*out, ec);
    if (ec) {
      std::cerr << "mvhsictl: cannot create " << *out << ": " << ec.message() << "\n";
      exitWith(kExitUsage);
    }
    writeText(fs::path(*out) / "kinetics.json", report.kinetics.dump(2) + "\n");
    writeText(fs::path(*out) / "sto2.svg", report.svg);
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
