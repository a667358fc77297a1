// SPDX-License-Identifier: Apache-2.0
#include "protocol_follow.h"

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

namespace mvhsi::ctl {

using nlohmann::json;

CLI::App* protocolCommand(CLI::App& app) {
  for (CLI::App* cmd : app.get_subcommands([](CLI::App* c) { return c->get_name() == "protocol"; }))
    return cmd;
  CLI::App* cmd =
      app.add_subcommand("protocol", "Protocol runs: timed capture series with prompts (docs/protocols.md)");
  cmd->require_subcommand(1);
  return cmd;
}

std::string operatorName() {
  for (const char* var : {"MVHSI_OPERATOR", "USER"})
    if (const char* v = std::getenv(var); v && *v) return v;
  return "";
}

namespace {

std::string pct(const json& v) {
  return v.is_number() ? fmt::format("{:.1f} %", 100 * v.get<double>()) : "–";
}

std::string stageLine(const json& d) {
  if (d.value("phase", "") == "skipped")
    return fmt::format("stage {} skipped: {}", d.value("stage", ""), d.value("reason", ""));
  if (d.value("phase", "") == "end")
    return fmt::format("stage {} ended ({}): {} capture(s), {} slot(s) missed, {:.1f} s",
                       d.value("stage", ""), d.value("outcome", ""), d.value("captures", 0),
                       d.value("slots_missed", 0), d.value("active_s", 0.0));
  std::string length = d.contains("duration_s") ? fmt::format("{:g} s", d["duration_s"].get<double>())
                                                : fmt::format("{} capture(s)", d.value("count", 0));
  std::string cadence = d["cadence_s"].is_number() ? fmt::format("every {:g} s", d["cadence_s"].get<double>())
                                                   : "as fast as the rig allows";
  return fmt::format("stage {} started: {}, {}{}", d.value("stage", ""), length, cadence,
                     d.value("resumable", true) ? "" : " (cannot be paused)");
}

std::string interruptionLine(const json& d) {
  const std::string kind = d.value("kind", "");
  const std::string by = d.value("by", "");
  if (kind == "pause_requested") return "pause requested by " + by + " (at the next safe point)";
  if (kind == "pause")
    return d.value("resumable", true)
               ? "paused by " + by + " in stage " + d.value("stage", "")
               : "pause in stage " + d.value("stage", "") + ": " + d.value("effect", "");
  if (kind == "resume") return fmt::format("resumed by {} after {:.1f} s", by, d.value("paused_s", 0.0));
  if (kind == "suspend") return "SUSPENDED (" + d.value("suspender", "") + "): " + d.value("reason", "");
  if (kind == "unsuspend")
    return fmt::format("suspension cleared after {:.1f} s: {}", d.value("suspended_s", 0.0),
                       d.value("detail", ""));
  if (kind == "stop_requested") return "stop requested by " + by;
  if (kind == "abort_requested") return "abort requested by " + by;
  return kind + ": " + d.value("reason", d.value("detail", ""));
}

}  // namespace

std::string describeDocument(const std::string& text) {
  const json env = json::parse(text, nullptr, false);
  if (env.is_discarded()) return "";
  const std::string name = env.value("name", "");
  const json d = env.value("doc", json::object());
  const std::string t = fmt::format("[{:7.1f} s] ", env.value("time_s", 0.0));
  if (name == "start")
    return t + fmt::format("run {}: protocol {} ({} stages, {} captures planned) for subject {}",
                           env.value("run_id", ""), d.value("protocol", json::object()).value("name", ""),
                           d.value("stages", json::array()).size(), d.value("planned_captures", 0),
                           d.value("subject_id", ""));
  if (name == "stage") return t + stageLine(d);
  if (name == "prompt")
    return t + "PROMPT (" + d.value("stage", "") + "): " + d.value("text", "") + "  → mvhsictl protocol ack";
  if (name == "ack")
    return t + fmt::format("acknowledged by {} ({}) after {:.1f} s", d.value("by", ""), d.value("via", ""),
                           d.value("waited_s", 0.0));
  if (name == "event")
    return t + fmt::format("capture {} ({} +{:.1f} s): {} {}{}", d.value("seq_num", 0), d.value("stage", ""),
                           d.value("stage_time_s", 0.0), d.value("capture_id", ""), d.value("state", ""),
                           d.value("error", "").empty() ? "" : ": " + d.value("error", ""));
  if (name == "event_update") {
    std::string rois;
    const json roi_values = d.value("rois", json::object());
    for (const auto& [roi, v] : roi_values.items())
      rois += fmt::format("{}{} {}", rois.empty() ? "" : ", ", roi, pct(v.value("sto2_mean", json())));
    const std::string processing = d.value("processing", json::object()).value("state", "");
    return t + fmt::format("StO2 of {}: {}{}", d.value("capture_id", ""), rois.empty() ? "none" : rois,
                           processing == "complete" ? "" : " (processing " + processing + ")");
  }
  if (name == "interruption") return t + interruptionLine(d);
  if (name == "warning") return t + "warning: " + d.value("message", "");
  if (name == "stop")
    return t + fmt::format("run {} ended: {}{}", env.value("run_id", ""), d.value("exit_status", ""),
                           d.value("reason", "").empty() ? "" : " — " + d.value("reason", ""));
  return "";
}

namespace {

std::atomic<bool> g_detach{false};
void onSigint(int) { g_detach.store(true); }

// The status block under the document lines, redrawn in place on a terminal.
class LiveDisplay {
 public:
  explicit LiveDisplay(bool tty) : tty_(tty) {}
  void line(const std::string& text) {
    std::lock_guard lock(mutex_);
    clear();
    std::cerr << text << "\n";
    draw();
  }
  void status(std::vector<std::string> lines) {
    std::lock_guard lock(mutex_);
    clear();
    block_ = std::move(lines);
    draw();
  }
  void done() {
    std::lock_guard lock(mutex_);
    clear();
    block_.clear();
  }

 private:
  void clear() {
    if (!tty_) return;
    for (int i = 0; i < drawn_; ++i) std::cerr << "\x1b[1A\x1b[2K";
    drawn_ = 0;
  }
  void draw() {
    if (!tty_) return;
    for (const auto& l : block_) std::cerr << "\x1b[2m" << l << "\x1b[0m\n";
    drawn_ = int(block_.size());
    std::cerr << std::flush;
  }
  bool tty_;
  std::mutex mutex_;
  std::vector<std::string> block_;
  int drawn_ = 0;
};

std::vector<std::string> statusBlock(const v1::RunInfo& r) {
  std::vector<std::string> out;
  const std::string state = v1::RunState_Name(r.state()).substr(10);  // RUN_STATE_…
  out.push_back(fmt::format("  {} {}  {}  subject {}  captures {}/{}{}", r.protocol(), r.run_id(), state,
                            r.subject_id(), r.captures(), r.captures_planned(),
                            r.pause_requested() ? "  (pause requested)" : ""));
  if (r.stage_index() >= 0 && !r.stage().empty())
    out.push_back(fmt::format(
        "  stage {}/{} {}: {:.1f} s elapsed{}", r.stage_index() + 1, r.stages(), r.stage(),
        r.stage_elapsed_s(),
        r.stage_remaining_s() >= 0 ? fmt::format(", {:.1f} s remaining", r.stage_remaining_s()) : ""));
  if (r.has_prompt()) out.push_back("  waiting for: " + r.prompt().text() + "  (mvhsictl protocol ack)");
  if (!r.suspension().empty()) out.push_back("  suspended: " + r.suspension());
  if (r.last_sto2_size() > 0) {
    std::string s;
    for (const auto& v : r.last_sto2())
      s += fmt::format("{}{} {:.1f} %", s.empty() ? "" : ", ", v.name(), 100 * v.sto2());
    out.push_back("  last StO2: " + s);
  }
  return out;
}

}  // namespace

int followRun(const Session& s, const std::string& run_id) {
  const bool json_out = s.globals.json;
  LiveDisplay display(!json_out && ::isatty(2));
  Client c = s.connect();
  v1::WatchRunRequest req;
  req.set_run_id(run_id);
  auto ctx = c.context(true);
  auto reader = c.protocols->WatchRun(ctx.get(), req);
  g_detach.store(false);
  ::signal(SIGINT, onSigint);
  std::atomic<bool> finished{false};
  // The live status (and Ctrl-C) on a second thread; the documents on this one.
  std::jthread poller([&](std::stop_token st) {
    Client pc = s.connect();
    while (!st.stop_requested() && !finished.load()) {
      if (g_detach.exchange(false)) {
        display.line("mvhsictl: detached; the run goes on (mvhsictl protocol watch " + run_id + ")");
        ctx->TryCancel();
        return;
      }
      if (!json_out && ::isatty(2)) {
        v1::GetRunRequest g;
        g.set_run_id(run_id);
        v1::RunInfo info;
        auto pctx = pc.context();
        if (pc.protocols->GetRun(pctx.get(), g, &info).ok()) display.status(statusBlock(info));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
  });
  v1::RunDocument d;
  std::string exit_status;
  while (reader->Read(&d)) {
    if (json_out) {
      std::cout << d.json() << "\n" << std::flush;
    } else if (const std::string line = describeDocument(d.json()); !line.empty()) {
      display.line(line);
    }
    if (d.name() == "stop") {
      const json stop = json::parse(d.json(), nullptr, false);
      if (stop.is_object()) exit_status = stop.value("doc", json::object()).value("exit_status", "fail");
    }
  }
  finished.store(true);
  poller.request_stop();
  poller.join();
  display.done();
  ::signal(SIGINT, SIG_DFL);
  const grpc::Status st = reader->Finish();
  if (!st.ok() && st.error_code() != grpc::CANCELLED) return reportError(st, s.globals.server);
  if (exit_status.empty()) return st.error_code() == grpc::CANCELLED ? kExitOk : kExitIncomplete;
  return exit_status == "success" ? kExitOk : kExitIncomplete;
}

}  // namespace mvhsi::ctl
