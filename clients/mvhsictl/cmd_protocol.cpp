// SPDX-License-Identifier: Apache-2.0
#include <filesystem>
#include <fstream>
#include <sstream>

#include "protocol_follow.h"

namespace mvhsi::ctl {

namespace {

struct RunOptions {
  std::string protocol, subject, session, operator_name, notes, references;
  bool wait = false, ack_all = false;
};

// NAME of a shipped protocol, or a FILE (anything with a '/' or a .yaml/.yml ending, or an existing path).
v1::StartRunRequest startRequest(const RunOptions& o) {
  namespace fs = std::filesystem;
  v1::StartRunRequest req;
  const fs::path p(o.protocol);
  std::error_code ec;
  const bool file = o.protocol.find('/') != std::string::npos || p.extension() == ".yaml" ||
                    p.extension() == ".yml" || fs::is_regular_file(p, ec);
  if (file) {
    std::ifstream in(p, std::ios::binary);
    if (!in) {
      std::cerr << "mvhsictl: cannot read protocol file " << o.protocol << "\n";
      exitWith(kExitUsage);
    }
    std::stringstream ss;
    ss << in.rdbuf();
    req.set_content(ss.str());
    req.set_file_name(p.filename().string());
  } else {
    req.set_protocol(o.protocol);
  }
  req.set_subject_id(o.subject);
  req.set_session_id(o.session);
  req.set_operator_(o.operator_name.empty() ? operatorName() : o.operator_name);
  req.set_notes(o.notes);
  req.set_references_from(o.references);
  req.set_ack_all(o.ack_all);
  return req;
}

}  // namespace

// `mvhsictl protocol run NAME|FILE --subject ID [--session ID] [--operator NAME] [--references ID] [--wait]
// [--ack-all] [--json]`: starts the run and prints its id; --wait (implied by --json) follows it to its stop.
void register_protocol(CLI::App& app, Session& s) {
  CLI::App* protocol = protocolCommand(app);
  auto* cmd =
      protocol->add_subcommand("run", "Start a protocol run (a shipped protocol's name or a YAML file)");
  auto o = std::make_shared<RunOptions>();
  cmd->add_option("protocol", o->protocol, "occlusion | blood-phantom | FILE.yaml")->required();
  cmd->add_option("--subject", o->subject, "Pseudonymous subject id")->required();
  cmd->add_option("--session", o->session, "Session id");
  cmd->add_option("--operator", o->operator_name, "Who runs it (default $MVHSI_OPERATOR or $USER)");
  cmd->add_option("--notes", o->notes, "Free text");
  cmd->add_option("--references", o->references, "Skip the reference stages: use this reference capture");
  cmd->add_flag("--wait", o->wait, "Follow the run to its end (exit 3 unless it succeeds)");
  cmd->add_flag(
      "--ack-all", o->ack_all,
      "The daemon acknowledges every prompt itself (simulated rigs only; recorded in the documents)");
  cmd->callback([&s, o] {
    const v1::StartRunRequest req = startRequest(*o);
    auto resp = call<v1::RunResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.protocols->StartRun(ctx, req, r); });
    const std::string id = resp.run().run_id();
    if (!s.globals.json && !o->wait) {
      std::cout << id << "\n";
      return;
    }
    const int code = followRun(s, id);
    if (!s.globals.json) std::cout << id << "\n";
    if (code != kExitOk) exitWith(code);
  });
}

}  // namespace mvhsi::ctl
