// SPDX-License-Identifier: Apache-2.0
#include "daemon/processing/processing_runner.h"

#include <unistd.h>

#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "core/base/status_code_name.h"
#include "core/capture/processed_files.h"
#include "daemon/processing/child_process.h"

namespace mvhsi::daemon {

namespace fs = std::filesystem;
using capture::ProcessingState;

std::optional<ProcessingProgress> parseProgressLine(const std::string& line) {
  if (line.empty() || line[0] != '{') return std::nullopt;
  try {
    const nlohmann::json j = nlohmann::json::parse(line);
    if (!j.is_object()) return std::nullopt;
    ProcessingProgress p;
    if (j.contains("stage") && j["stage"].is_string()) p.stage = j["stage"];
    for (const char* k : {"fraction", "progress"})
      if (j.contains(k) && j[k].is_number()) p.fraction = std::clamp(j[k].get<double>(), 0.0, 1.0);
    if (j.contains("message") && j["message"].is_string()) p.message = j["message"];
    return p;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

ProcessingRunner::ProcessingRunner(ProcessingConfig config, std::shared_ptr<spdlog::logger> logger)
    : config_(std::move(config)), log_(std::move(logger)) {
  if (config_.enabled) warmUp();
}

std::vector<std::string> ProcessingRunner::expand(const ProcessingJob& job, const fs::path& out_dir) const {
  std::vector<std::string> argv;
  for (std::string a : config_.command) {
    auto replace = [&](const std::string& key, const std::string& value) {
      for (size_t pos; (pos = a.find(key)) != std::string::npos;) a.replace(pos, key.size(), value);
    };
    replace("{capture_dir}", job.capture_dir.string());
    replace("{out_dir}", out_dir.string());
    replace("{capture_id}", job.capture_id);
    replace("{data_root}", job.data_root.string());
    replace("{rig}", config_.rig.string());
    replace("{regions}", job.regions.string());
    argv.push_back(a);
  }
  if (!config_.command_given && !job.regions.empty()) {
    argv.push_back("--regions");
    argv.push_back(job.regions.string());
  }
  return argv;
}

StatusOr<fs::path> ProcessingRunner::resolveProgram(const std::string& program) {
  if (program.find('/') != std::string::npos) {
    if (::access(program.c_str(), X_OK) == 0) return fs::absolute(program);
    return absl::NotFoundError(fmt::format("processing program {} is not an executable file", program));
  }
  std::vector<fs::path> dirs;
  if (const char* path = std::getenv("PATH")) {
    std::string p = path;
    for (size_t start = 0;;) {
      const size_t end = p.find(':', start);
      dirs.emplace_back(p.substr(start, end - start));
      if (end == std::string::npos) break;
      start = end + 1;
    }
  }
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    dirs.push_back(self.parent_path());
    dirs.push_back(self.parent_path().parent_path() / "tools" /
                   "mvhsi");  // build tree: build/daemon → build/tools/mvhsi
  }
  std::string searched;
  for (const fs::path& d : dirs) {
    if (d.empty()) continue;
    const fs::path c = d / program;
    if (::access(c.c_str(), X_OK) == 0 && fs::is_regular_file(c, ec)) return c;
    searched += (searched.empty() ? "" : ":") + d.string();
  }
  return absl::NotFoundError(fmt::format(
      "processing program '{}' not found (searched {}); install it or set processing.command in the config",
      program, searched));
}

namespace {

// Replaces `to` by `from` (both directories): moves an existing `to` aside first.
Status replaceDir(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  const fs::path old = to.parent_path() / ("." + to.filename().string() + ".old");
  fs::remove_all(old, ec);
  if (fs::exists(to, ec)) {
    fs::rename(to, old, ec);
    if (ec) return absl::InternalError(fmt::format("cannot move {} aside: {}", to.string(), ec.message()));
  }
  fs::rename(from, to, ec);
  if (ec)
    return absl::InternalError(
        fmt::format("cannot rename {} to {}: {}", from.string(), to.string(), ec.message()));
  fs::remove_all(old, ec);
  return fsyncDirectory(to.parent_path());
}

// processing.log and the last lines of output, for the error message.
class OutputLog {
 public:
  explicit OutputLog(const fs::path& path) : file_(path) {}
  void command(const std::string& cmdline) { file_ << "$ " << cmdline << "\n"; }
  // A progress line is logged only; any other line is also kept for the error message.
  void line(const std::string& text, bool progress) {
    file_ << text << "\n";
    if (progress) return;
    tail_.push_back(text);
    if (tail_.size() > 5) tail_.pop_front();
  }
  std::string tail() const {
    std::string t;
    for (const auto& l : tail_) t += (t.empty() ? "" : " | ") + l;
    return t;
  }
  void close() { file_.close(); }

 private:
  std::ofstream file_;
  std::deque<std::string> tail_;
};

// What the exit says, as the outcome's state and error; `user_cancel`: the stop was a user's cancel, not the
// daemon's shutdown.
void classify(const ChildExit& exit, bool user_cancel, const ProcessingConfig& config,
              ProcessingOutcome& out) {
  out.exit_code = exit.exit_code;
  out.signal = exit.signal;
  out.state = ProcessingState::Failed;
  out.code =
      exit.timed_out && !exit.cancelled ? absl::StatusCode::kDeadlineExceeded : absl::StatusCode::kInternal;
  if (exit.cancelled && user_cancel) {
    out.state = ProcessingState::Cancelled;
    out.error = "processing cancelled";
  } else if (exit.cancelled) {
    out.state = ProcessingState::Interrupted;
    out.error = "processing stopped: the daemon is shutting down; reprocess the capture later";
  } else if (exit.timed_out) {
    out.error = fmt::format("processing timed out after {:.0f} s (processing.timeout_s) and was killed",
                            config.timeout_s);
  } else if (out.signal != 0) {
    out.error =
        fmt::format("processing crashed: killed by signal {} ({})", out.signal, strsignal(out.signal));
  } else if (out.exit_code != 0) {
    out.error = fmt::format("processing exited with status {}", out.exit_code);
  } else {
    out.state = ProcessingState::Complete;
  }
}

// processed/files.json: every file of the run with its size and SHA-256, computed once now (results.json
// gives them for the pipeline's outputs), so listing and serving the processed files never hashes them again.
void indexResults(const fs::path& partial, ProcessingOutcome& out) {
  if (out.state != ProcessingState::Complete) return;
  auto index = capture::indexProcessedFiles(partial);
  Status st =
      index.ok() ? writeFileAtomic(partial / capture::kProcessedFilesFile, index->dump()) : index.status();
  if (!st.ok()) {
    out.state = ProcessingState::Failed;
    out.error = fmt::format("cannot record the processed files: {}", messageOf(st));
  }
}

// processed.partial becomes processed/ after a complete run, processed.failed/ after a failed or
// interrupted one; a cancelled one's is removed (nothing of it is published).
void keepResultsDir(const ProcessingJob& job, const fs::path& partial, ProcessingOutcome& out) {
  if (out.state == ProcessingState::Cancelled) {
    std::error_code ec;
    fs::remove_all(partial, ec);
    if (!ec) return;
    out.state = ProcessingState::Failed;
    out.error += fmt::format("; cannot remove {}: {}", partial.string(), ec.message());
  }
  const fs::path done = job.capture_dir / "processed";
  const fs::path failed = job.capture_dir / "processed.failed";
  Status moved = replaceDir(partial, out.state == ProcessingState::Complete ? done : failed);
  if (!moved.ok()) {
    out.state = ProcessingState::Failed;
    out.error += (out.error.empty() ? "" : "; ") + messageOf(moved);
  }
  out.results_dir = out.state == ProcessingState::Complete ? done : failed;
}

// The raw capture must be exactly as it was.
void verifyRawFiles(const ProcessingJob& job, ProcessingOutcome& out) {
  for (const capture::FileEntry& f : job.raw_files) {
    auto sha = sha256File(job.capture_dir / f.path);
    if (!sha.ok() || *sha != f.sha256) {
      out.state = ProcessingState::Failed;
      out.error = fmt::format(
          "processing altered the raw file {} (checksum no longer matches); the capture needs inspection",
          f.path);
      out.code = absl::StatusCode::kDataLoss;
      return;
    }
  }
}

// The pipeline's answer to one job: its done line {"done": true, "ok": …, "error": …, "code": …} (the code
// of the failure's status by name, absent in older versions).
struct DoneLine {
  bool seen = false, ok = false;
  std::string error;
  std::optional<absl::StatusCode> code;
};

bool parseDoneLine(const std::string& line, DoneLine* done) {
  if (line.empty() || line[0] != '{') return false;
  try {
    const nlohmann::json j = nlohmann::json::parse(line);
    if (!j.is_object() || !j.value("done", false)) return false;
    done->seen = true;
    done->ok = j.value("ok", false);
    done->error = j.value("error", std::string());
    done->code = statusCodeFromName(j.value("code", std::string()));
    return true;
  } catch (const nlohmann::json::exception&) {
    return false;
  }
}

// What the worker's exit or done line says about the job.
void classifyWorker(const ChildExit& exit, const DoneLine& done, bool user_cancel,
                    const ProcessingConfig& config, ProcessingOutcome& out) {
  if (!exit.running) {
    classify(exit, user_cancel, config, out);
    if (out.state == ProcessingState::Complete) {  // it exited 0 by itself in the middle of a job
      out.state = ProcessingState::Failed;
      out.error = "the processing worker exited before finishing the capture";
    }
    return;
  }
  out.exit_code = done.ok ? 0 : 1;
  out.state = done.ok ? ProcessingState::Complete : ProcessingState::Failed;
  if (!done.ok) out.error = fmt::format("processing failed: {}", done.error);
  if (!done.ok) out.code = done.code.value_or(absl::StatusCode::kInternal);
}

}  // namespace

ProcessingRunner::~ProcessingRunner() = default;

void ProcessingRunner::warmUp() {
  if (config_.worker_command.empty() || (worker_ && !worker_->exited())) return;
  worker_.reset();
  std::vector<std::string> args;
  for (std::string a : config_.worker_command) {
    for (size_t pos; (pos = a.find("{rig}")) != std::string::npos;) a.replace(pos, 5, config_.rig.string());
    args.push_back(a);
  }
  auto program = resolveProgram(args.at(0));
  auto child = program.ok() ? ChildProcess::start(program->string(), args, "/", config_.nice, true)
                            : StatusOr<ChildProcess>(program.status());
  if (!child.ok()) {
    log_->warn("processing worker: {}; each capture starts its own process", messageOf(child.status()));
    return;
  }
  worker_ = std::make_unique<ChildProcess>(std::move(child).value());
  std::string cmdline;
  for (const auto& a : args) cmdline += (cmdline.empty() ? "" : " ") + a;
  log_->info("processing worker started: {}", cmdline);
}

ProcessingOutcome ProcessingRunner::run(const ProcessingJob& job,
                                        const std::function<void(const ProcessingProgress&)>& progress,
                                        std::stop_token shutdown, std::stop_token cancel) {
  using Steady = std::chrono::steady_clock;
  // The child is stopped on either; which one it was decides the outcome (a user's cancel wins: it was
  // asked for this capture).
  std::stop_source stop;
  std::stop_callback on_shutdown(shutdown, [&stop] { stop.request_stop(); });
  std::stop_callback on_cancel(cancel, [&stop] { stop.request_stop(); });
  const auto t0 = Steady::now();
  ProcessingOutcome out;
  out.state = ProcessingState::Failed;
  auto finish = [&] {
    out.duration_s = std::chrono::duration<double>(Steady::now() - t0).count();
    return out;
  };
  const fs::path partial = job.capture_dir / "processed.partial";
  std::error_code ec;
  fs::remove_all(partial, ec);
  fs::create_directories(partial, ec);
  if (ec) {
    out.error = fmt::format("cannot create {}: {}", partial.string(), ec.message());
    return out;
  }
  OutputLog log(partial / "processing.log");
  const auto seconds = [](double s) {
    return std::chrono::duration_cast<Steady::duration>(std::chrono::duration<double>(s));
  };
  DoneLine one_shot_done;  // a one-shot command's done line, when it prints one
  const auto on_line = [&](const std::string& line, bool is_stdout) {
    // The done line ends the job; it is not progress (the worker's is also read by its wait's `until`).
    DoneLine done;
    if (is_stdout && parseDoneLine(line, &done)) {
      if (!worker_) one_shot_done = done;
      log.line(line, true);
      return;
    }
    auto p = is_stdout ? parseProgressLine(line) : std::nullopt;
    if (p) progress(*p);
    log.line(line, p.has_value());
  };
  const auto deadline = t0 + seconds(config_.timeout_s);
  warmUp();
  if (worker_) {
    nlohmann::json line = {{"capture", job.capture_dir.string()}, {"out", partial.string()}};
    if (!job.regions.empty()) line["regions"] = job.regions.string();
    log.command(fmt::format("(worker pid {}) {}", worker_->pid(), line.dump()));
    log_->info("processing {}: in the worker, job {}", job.capture_id, line.dump());
    Status sent = worker_->writeLine(line.dump());
    DoneLine done;
    ChildExit exit;
    if (sent.ok()) {
      exit = worker_->wait(
          deadline, seconds(config_.kill_grace_s), stop.get_token(), on_line,
          [&](const std::string& l, bool is_stdout) { return is_stdout && parseDoneLine(l, &done); });
    } else {
      exit = worker_->wait(Steady::now(), seconds(config_.kill_grace_s), {}, on_line);  // stops what is left
      exit.timed_out = false;
    }
    finish();
    classifyWorker(exit, done, cancel.stop_requested(), config_, out);
    if (!sent.ok()) out.error = messageOf(sent);
    if (!exit.running) worker_.reset();  // restarted below, before the next capture comes
  } else {
    const std::vector<std::string> args = expand(job, partial);
    auto program = resolveProgram(args.at(0));
    if (!program.ok()) {
      out.error = messageOf(program.status());
      log.close();
      fs::remove_all(partial, ec);
      return finish();
    }
    std::string cmdline;
    for (const auto& a : args) cmdline += (cmdline.empty() ? "" : " ") + a;
    log.command(cmdline);
    log_->info("processing {}: {}", job.capture_id, cmdline);
    auto child = ChildProcess::start(program->string(), args, partial.string(), config_.nice);
    if (!child.ok()) {
      out.error = messageOf(child.status());
      log.close();
      fs::remove_all(partial, ec);
      return finish();
    }
    const ChildExit exit = child->wait(deadline, seconds(config_.kill_grace_s), stop.get_token(), on_line);
    finish();
    classify(exit, cancel.stop_requested(), config_, out);
    // A pipeline that failed and said why (mvhsi fuse --progress json) gives the stream its own code.
    if (out.state == ProcessingState::Failed && out.exit_code > 0 && one_shot_done.code)
      out.code = *one_shot_done.code;
  }
  verifyRawFiles(job, out);
  if (out.state != ProcessingState::Complete && out.state != ProcessingState::Cancelled &&
      !log.tail().empty())
    out.error += "; last output: " + log.tail();
  log.close();
  indexResults(partial, out);
  keepResultsDir(job, partial, out);
  if (out.state == ProcessingState::Complete)
    log_->info("processing {}: complete in {:.1f} s", job.capture_id, out.duration_s);
  else
    log_->warn("processing {}: {}: {}", job.capture_id, toString(out.state), out.error);
  // A worker that died or was cancelled is replaced now, not when a capture waits; not while shutting down.
  if (!shutdown.stop_requested()) warmUp();
  return out;
}

}  // namespace mvhsi::daemon
