// SPDX-License-Identifier: Apache-2.0
// `mvhsi audit verify FILE [--head HASH] [--json]`: checks mvhsid's hash-chained audit log
// (core/base/hash_chain.h, docs/security.md). Exit 0 when the chain is intact (and ends at --head, if given),
// 1 when a line was edited, removed, moved or cut short, or the head differs; each break is listed.
#include <CLI/CLI.hpp>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/base/hash_chain.h"

namespace mvhsi::tools {
namespace {

struct AuditArgs {
  std::string file, head;
  bool json = false;
};

int verifyAudit(const AuditArgs& a) {
  auto report = verifyChainFile(a.file);
  if (!report.ok()) {
    std::cerr << "mvhsi audit verify: " << messageOf(report.status()) << "\n";
    return 1;
  }
  // Cutting lines off the end leaves a valid chain: only an earlier copy of the head (mvhsid logs it to the
  // journal at start and stop) tells.
  const bool head_ok = a.head.empty() || a.head == report->head;
  const bool ok = report->intact() && head_ok;
  if (a.json) {
    nlohmann::json breaks = nlohmann::json::array();
    for (const auto& b : report->breaks) breaks.push_back({{"line", b.line}, {"what", b.what}});
    nlohmann::json j = {{"file", a.file},
                        {"lines", report->lines},
                        {"head", report->head},
                        {"intact", ok},
                        {"breaks", breaks}};
    if (!a.head.empty()) j["head_matches"] = head_ok;
    std::cout << j.dump() << "\n";
  } else {
    for (const auto& b : report->breaks) std::cout << a.file << ":" << b.line << ": " << b.what << "\n";
    if (!head_ok)
      std::cout << a.file << ": the chain ends at " << report->head << ", not at " << a.head
                << ": lines were cut off the end (or added after it)\n";
    std::cout << a.file << ": " << report->lines << " lines, " << (ok ? "intact" : "NOT intact") << ", head "
              << report->head << "\n";
  }
  return ok ? 0 : 1;
}

}  // namespace

void register_audit(CLI::App& app) {
  auto* cmd = app.add_subcommand("audit", "mvhsid's audit trail");
  cmd->require_subcommand(1);
  auto args = std::make_shared<AuditArgs>();
  auto* verify =
      cmd->add_subcommand("verify", "Check the hash chain: detects edited, removed or moved lines");
  verify->add_option("file", args->file, "The audit log (<data>/audit.log)")->required();
  verify->add_option("--head", args->head,
                     "The head hash mvhsid last logged: also detects lines cut off the end");
  verify->add_flag("--json", args->json, "Machine-readable output");
  verify->callback([args] {
    if (const int code = verifyAudit(*args); code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace mvhsi::tools
