// SPDX-License-Identifier: Apache-2.0
// What the `mvhsictl protocol …` subcommands share: the `protocol` command itself, following a run's
// documents (JSON lines, or one readable line each plus a live status block on a terminal), who the
// operator is.
#pragma once

#include <string>

#include "session.h"

namespace mvhsi::ctl {

// The `protocol` subcommand, created by whichever cmd_protocol*.cpp registers first.
CLI::App* protocolCommand(CLI::App& app);

// $MVHSI_OPERATOR, else $USER, else "".
std::string operatorName();

// Follows the run's documents to its stop: with --json each document on one line (stdout), else one line
// per document on stderr and, on a terminal, a status block (stage, elapsed/remaining, the prompt waiting,
// the last StO2 per ROI) redrawn as the run goes. Ctrl-C detaches (the run goes on). Returns the exit code:
// 0 for exit_status success, 3 for abort/fail or a stream that ended before the stop.
int followRun(const Session& s, const std::string& run_id);

// One line for a document ("" for those not worth a line).
std::string describeDocument(const std::string& json);

}  // namespace mvhsi::ctl
