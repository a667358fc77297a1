// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "download.h"
#include "protocol_follow.h"

namespace mvhsi::ctl {

namespace {

namespace fs = std::filesystem;

std::string stateName(v1::RunState s) { return v1::RunState_Name(s).substr(10); }  // RUN_STATE_…

void printRuns(const v1::ListRunsResponse& r) {
  std::cout << fmt::format("{:<24} {:<14} {:<12} {:<10} {:>8}  {}\n", "RUN", "PROTOCOL", "SUBJECT", "STATE",
                           "CAPTURES", "REASON");
  for (const auto& run : r.runs())
    std::cout << fmt::format("{:<24} {:<14} {:<12} {:<10} {:>8}  {}\n", run.run_id(), run.protocol(),
                             run.subject_id(), stateName(run.state()), run.captures(), run.reason());
}

void printRun(const v1::RunInfo& r) {
  std::cout << fmt::format("run       {}\nprotocol  {} ({})\nsubject   {} session {}\noperator  {}\n",
                           r.run_id(), r.protocol(), r.protocol_sha256().substr(0, 16), r.subject_id(),
                           r.session_id(), r.operator_());
  std::cout << fmt::format("state     {}{}\n", stateName(r.state()),
                           r.exit_status().empty() ? "" : " (exit_status " + r.exit_status() + ")");
  if (!r.reason().empty()) std::cout << "reason    " << r.reason() << "\n";
  std::cout << fmt::format("time      {} → {}\ncaptures  {}\n", r.started_at(), r.stopped_at(), r.captures());
  if (r.active()) {
    std::cout << fmt::format("stage     {}/{} {} ({:.1f} s elapsed)\n", r.stage_index() + 1, r.stages(),
                             r.stage(), r.stage_elapsed_s());
    if (r.has_prompt()) std::cout << "prompt    " << r.prompt().text() << "\n";
    if (!r.suspension().empty()) std::cout << "suspended " << r.suspension() << "\n";
  }
  std::cout << "directory " << r.directory() << "\n";
  if (r.files_size() > 0) {
    std::cout << "files\n";
    for (const auto& f : r.files())
      std::cout << fmt::format("  {:<42} {:>10}  {}\n", f.path(), humanBytes(f.bytes()),
                               f.sha256().substr(0, 16));
  }
}

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::cerr << "mvhsictl: cannot read " << path << "\n";
    exitWith(kExitUsage);
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every file of the run into DEST/<run>/, each checked against its listed SHA-256.
void fetchRun(const Session& s, const std::string& id, const std::string& dest) {
  v1::GetRunRequest g;
  g.set_run_id(id);
  g.set_with_files(true);
  const auto run =
      call<v1::RunInfo>(s, [&](Client& c, auto* ctx, auto* r) { return c.protocols->GetRun(ctx, g, r); });
  const fs::path root = fs::path(dest) / run.run_id();
  Client c = s.connect();
  int bad = 0;
  for (const auto& f : run.files()) {
    const fs::path out = root / f.path();
    v1::DownloadRunFileRequest req;
    req.set_run_id(run.run_id());
    req.set_path(f.path());
    auto ctx = c.context(true);
    auto reader = c.protocols->DownloadRunFile(ctx.get(), req);
    const bool ok = receiveFile(s, *reader, f.sha256(), false, out).ok;
    bad += !ok;
    if (!s.globals.json)
      std::cout << fmt::format("{}  {:<42} {:>10}\n", ok ? "ok " : "BAD", f.path(), humanBytes(f.bytes()));
  }
  if (!s.globals.json)
    std::cout << fmt::format(
        "{} files in {}{}\n", run.files_size(), root.string(),
        bad ? fmt::format(" — {} failed verification (.bad)", bad) : ", all checksums verified");
  if (bad) exitWith(kExitIncomplete);
}

}  // namespace

// `mvhsictl protocol list|show|fetch|shipped|check`.
void register_protocol_query(CLI::App& app, Session& s) {
  CLI::App* protocol = protocolCommand(app);

  auto* list = protocol->add_subcommand("list", "List protocol runs, newest first");
  auto lreq = std::make_shared<v1::ListRunsRequest>();
  list->add_option_function<std::string>("--subject",
                                         [lreq](const std::string& v) { lreq->set_subject_id(v); });
  list->add_option_function<std::string>("--session",
                                         [lreq](const std::string& v) { lreq->set_session_id(v); });
  list->add_option_function<std::string>("--protocol",
                                         [lreq](const std::string& v) { lreq->set_protocol(v); });
  list->add_option_function<int>("--limit", [lreq](int v) { lreq->set_limit(v); });
  list->callback([&s, lreq] {
    auto resp = call<v1::ListRunsResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.protocols->ListRuns(ctx, *lreq, r); });
    print(s, resp, printRuns);
  });

  auto* show = protocol->add_subcommand("show", "A run's state, reason and files");
  auto sreq = std::make_shared<v1::GetRunRequest>();
  show->add_option_function<std::string>(
      "run", [sreq](const std::string& v) { sreq->set_run_id(v); }, "Run id (default: the active run)");
  show->add_flag_function(
      "--files", [sreq](int64_t) { sreq->set_with_files(true); }, "List its files");
  show->callback([&s, sreq] {
    auto resp = call<v1::RunInfo>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.protocols->GetRun(ctx, *sreq, r); });
    print(s, resp, printRun);
  });

  auto* fetch = protocol->add_subcommand("fetch", "Download a run's documents (and report) into DEST/<run>/");
  auto id = std::make_shared<std::string>();
  auto dest = std::make_shared<std::string>();
  fetch->add_option("run", *id)->required();
  fetch->add_option("dest", *dest)->required();
  fetch->callback([&s, id, dest] { fetchRun(s, *id, *dest); });

  auto* shipped = protocol->add_subcommand("shipped", "The protocols the daemon ships");
  shipped->callback([&s] {
    v1::ListProtocolsRequest req;
    auto resp = call<v1::ListProtocolsResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.protocols->ListProtocols(ctx, req, r); });
    print(s, resp, [](const v1::ListProtocolsResponse& m) {
      for (const auto& p : m.protocols())
        std::cout << fmt::format("{:<14} {} ({} stages, {} captures, {:.1f} min)\n", p.name(), p.title(),
                                 p.stages_size(), p.planned_captures(), p.planned_duration_s() / 60);
    });
  });

  auto* check =
      protocol->add_subcommand("check", "Validate a protocol file (errors name the file, line and key)");
  auto file = std::make_shared<std::string>();
  check->add_option("file", *file)->required();
  check->callback([&s, file] {
    v1::ValidateProtocolRequest req;
    req.set_content(readText(*file));
    req.set_file_name(fs::path(*file).filename().string());
    auto resp = call<v1::ProtocolInfo>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.protocols->ValidateProtocol(ctx, req, r); });
    print(s, resp, [](const v1::ProtocolInfo& p) {
      std::cout << fmt::format("{}: valid, {} stages, {} captures planned, {:.1f} min\n", p.name(),
                               p.stages_size(), p.planned_captures(), p.planned_duration_s() / 60);
    });
  });
}

}  // namespace mvhsi::ctl
