// SPDX-License-Identifier: Apache-2.0
// Runs the post-capture processing command (default `mvhsi fuse <capture_dir> --out <out_dir> --progress
// json`) as a supervised child: its own process group, niced, stdin from /dev/null, a timeout (SIGTERM, then
// SIGKILL after kill_grace_s), cancellable (daemon shutdown). It writes into <capture>/processed.partial,
// renamed to <capture>/processed only when it exits 0 — so a failed or crashed run never leaves a partial
// processed/ (it becomes processed.failed/ for inspection) and never touches the raw capture: the raw frames
// are read-only and their checksums are verified after the run. A cancelled run (CancelProcessing: `cancel`
// requested) is stopped the same way, but its processed.partial/ is removed, not kept: a cancelled capture
// publishes nothing new (an earlier processed/ stays as it was). A complete run's files are recorded with
// their sizes and checksums in processed/files.json (core/capture/processed_files.h).
//
// With config.worker_command (mvhsid's default: `mvhsi fuse --serve --progress json --rig {rig}`) the
// processing runs in a worker process that stays up between captures (libraries loaded, thread pool running,
// the rig's reconstruction tables prepared once), still its own niced process group: each capture is one
// JSON line on its stdin, {"capture": DIR, "out": DIR, "regions": FILE}, answered by the progress lines and
// a final {"done": true, "ok": …, "error": …, "code": …}. A worker that crashes, exits or overruns the
// timeout fails only that capture (as a crashed per-capture process would) and is replaced by a new one at
// once.
//
// Progress protocol: each stdout line that is a JSON object is progress:
//   {"stage": "reconstruct", "fraction": 0.4, "message": "matching view 2 of 4"}   (all fields optional;
// "progress" is accepted for "fraction"). Other stdout lines and all of stderr go to processing.log.
#pragma once

#include <spdlog/logger.h>

#include <filesystem>
#include <functional>
#include <memory>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "core/capture/manifest.h"
#include "daemon/config/daemon_config.h"

namespace mvhsi::daemon {

struct ProcessingJob {
  std::string capture_id;
  std::filesystem::path capture_dir;
  std::filesystem::path data_root;
  std::vector<capture::FileEntry> raw_files;  // verified unchanged after the run
  // Regions of interest (a protocol run's rois: mvhsi fuse --regions): the default command gets
  // `--regions FILE`, a configured one `{regions}`. Empty: none.
  std::filesystem::path regions{};
};

struct ProcessingProgress {
  std::string stage;
  double fraction = -1;  // < 0: unknown
  std::string message;
};

struct ProcessingOutcome {
  // Complete, Failed, Interrupted (shutdown) or Cancelled.
  capture::ProcessingState state = capture::ProcessingState::Failed;
  std::string error;  // what went wrong, with the log's last lines
  // Failed: why, as a status code: the pipeline's own when its done line gives one ("code"), else
  // DEADLINE_EXCEEDED for a timeout, DATA_LOSS for an altered raw file, INTERNAL for a crash or the rest.
  absl::StatusCode code = absl::StatusCode::kInternal;
  int exit_code = -1;  // when it exited
  int signal = 0;      // when it was killed
  double duration_s = 0;
  std::filesystem::path results_dir;  // processed/ (complete) or processed.failed/
};

class ChildProcess;

class ProcessingRunner {
 public:
  // With config.worker_command, starts the worker now.
  ProcessingRunner(ProcessingConfig config, std::shared_ptr<spdlog::logger> logger);
  ~ProcessingRunner();
  ProcessingRunner(const ProcessingRunner&) = delete;
  ProcessingRunner& operator=(const ProcessingRunner&) = delete;

  // Blocks until the command ends, times out, or is stopped: by `shutdown` (the daemon stops: Interrupted,
  // the worker is not restarted) or by `cancel` (a user's cancel: Cancelled, the worker is restarted at once
  // so the next capture finds it warm). Both stop the child's (or the worker's) whole process group.
  ProcessingOutcome run(const ProcessingJob& job,
                        const std::function<void(const ProcessingProgress&)>& progress,
                        std::stop_token shutdown = {}, std::stop_token cancel = {});

  // argv with placeholders replaced ({capture_dir}, {out_dir}, {capture_id}, {data_root}, {rig},
  // {regions}).
  std::vector<std::string> expand(const ProcessingJob& job, const std::filesystem::path& out_dir) const;
  // Absolute path of the program: as given if it has a '/', else from PATH, else beside this executable and
  // in the build tree's tools/mvhsi/. NotFound naming what was searched.
  static StatusOr<std::filesystem::path> resolveProgram(const std::string& program);

 private:
  // Starts the worker (config.worker_command) unless it is running; a worker that cannot start is logged
  // and each capture then runs the per-capture command.
  void warmUp();

  ProcessingConfig config_;
  std::shared_ptr<spdlog::logger> log_;
  std::unique_ptr<ChildProcess> worker_;
};

// Parses one stdout line; std::nullopt when it is not a JSON object.
std::optional<ProcessingProgress> parseProgressLine(const std::string& line);

}  // namespace mvhsi::daemon
