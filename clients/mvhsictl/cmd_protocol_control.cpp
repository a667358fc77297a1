// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>

#include "protocol_follow.h"

namespace mvhsi::ctl {

namespace {

void printRun(const Session& s, const v1::RunResponse& r, const char* what) {
  print(s, r, [what](const v1::RunResponse& m) {
    std::cout << fmt::format("run {}: {}\n", m.run().run_id(), what);
  });
}

// pause | resume | stop | abort [RUN] [--reason TEXT]
void addRequest(CLI::App* protocol, Session& s, const char* name, const char* help, const char* done,
                grpc::Status (v1::Protocols::Stub::*rpc)(grpc::ClientContext*, const v1::RunRequest&,
                                                         v1::RunResponse*)) {
  auto* cmd = protocol->add_subcommand(name, help);
  auto req = std::make_shared<v1::RunRequest>();
  cmd->add_option_function<std::string>(
      "run", [req](const std::string& v) { req->set_run_id(v); }, "Run id (default: the active run)");
  cmd->add_option_function<std::string>("--reason", [req](const std::string& v) { req->set_reason(v); });
  cmd->callback([&s, req, rpc, done] {
    req->set_operator_(operatorName());
    auto resp = call<v1::RunResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return ((*c.protocols).*rpc)(ctx, *req, r); });
    printRun(s, resp, done);
  });
}

}  // namespace

// `mvhsictl protocol pause|resume|stop|abort [RUN] [--reason T]`, `mvhsictl protocol ack [RUN] [--prompt
// SEQ]`, `mvhsictl protocol watch [RUN]`.
void register_protocol_control(CLI::App& app, Session& s) {
  CLI::App* protocol = protocolCommand(app);
  addRequest(protocol, s, "pause",
             "Pause the run at its next safe point (in a stage that cannot pause: abort)", "pause requested",
             &v1::Protocols::Stub::PauseRun);
  addRequest(protocol, s, "resume", "Resume a paused run", "resuming", &v1::Protocols::Stub::ResumeRun);
  addRequest(protocol, s, "stop", "End the run after its running capture (exit_status success)", "stopping",
             &v1::Protocols::Stub::StopRun);
  addRequest(protocol, s, "abort", "Abort the run now (the running capture is cut short)", "aborting",
             &v1::Protocols::Stub::AbortRun);

  auto* ack = protocol->add_subcommand("ack", "Acknowledge the prompt the run waits for");
  auto ack_req = std::make_shared<v1::AckPromptRequest>();
  ack->add_option_function<std::string>(
      "run", [ack_req](const std::string& v) { ack_req->set_run_id(v); }, "Run id (default: the active run)");
  ack->add_option_function<uint64_t>(
      "--prompt", [ack_req](uint64_t v) { ack_req->set_prompt_seq(v); },
      "Only if this prompt (its document's seq) is the one waiting");
  ack->callback([&s, ack_req] {
    ack_req->set_operator_(operatorName());
    v1::GetRunRequest g;
    g.set_run_id(ack_req->run_id());
    const auto before =
        call<v1::RunInfo>(s, [&](Client& c, auto* ctx, auto* r) { return c.protocols->GetRun(ctx, g, r); });
    auto resp = call<v1::RunResponse>(
        s, [&](Client& c, auto* ctx, auto* r) { return c.protocols->AckPrompt(ctx, *ack_req, r); });
    print(s, resp, [&](const v1::RunResponse& m) {
      std::cout << fmt::format("run {}: acknowledged \"{}\"\n", m.run().run_id(), before.prompt().text());
    });
  });

  auto* watch = protocol->add_subcommand("watch", "Follow a run's documents (live status on a terminal)");
  auto run = std::make_shared<std::string>();
  watch->add_option("run", *run, "Run id (default: the active run)");
  watch->callback([&s, run] {
    std::string id = *run;
    if (id.empty()) {
      v1::GetRunRequest g;
      id = call<v1::RunInfo>(s, [&](Client& c, auto* ctx, auto* r) {
             return c.protocols->GetRun(ctx, g, r);
           }).run_id();
    }
    if (int code = followRun(s, id)) exitWith(code);
  });
}

}  // namespace mvhsi::ctl
