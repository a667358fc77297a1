// SPDX-License-Identifier: Apache-2.0
#include "daemon/processing/processing_runner.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"

extern char** environ;

namespace mvhsi::daemon {

namespace fs = std::filesystem;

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
    : config_(std::move(config)), log_(std::move(logger)) {}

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

struct Fd {
  int fd = -1;
  Fd() = default;
  explicit Fd(int f) : fd(f) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() { reset(); }
  void reset() {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
};

Status makePipe(Fd& r, Fd& w) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return absl::InternalError(fmt::format("pipe: {}", std::strerror(errno)));
  r.fd = p[0];
  w.fd = p[1];
  return OkStatus();
}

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

}  // namespace

ProcessingOutcome ProcessingRunner::run(const ProcessingJob& job,
                                        const std::function<void(const ProcessingProgress&)>& progress,
                                        std::stop_token cancel) {
  using Steady = std::chrono::steady_clock;
  const auto t0 = Steady::now();
  ProcessingOutcome out;
  out.state = "failed";
  auto finishTime = [&] { out.duration_s = std::chrono::duration<double>(Steady::now() - t0).count(); };
  const fs::path partial = job.capture_dir / "processed.partial";
  const fs::path done = job.capture_dir / "processed";
  const fs::path failed = job.capture_dir / "processed.failed";
  std::error_code ec;
  fs::remove_all(partial, ec);
  fs::create_directories(partial, ec);
  if (ec) {
    out.error = fmt::format("cannot create {}: {}", partial.string(), ec.message());
    return out;
  }
  const std::vector<std::string> args = expand(job, partial);
  auto program = resolveProgram(args.at(0));
  if (!program.ok()) {
    out.error = messageOf(program.status());
    fs::remove_all(partial, ec);
    finishTime();
    return out;
  }
  std::ofstream log_file(partial / "processing.log");
  std::string cmdline;
  for (const auto& a : args) cmdline += (cmdline.empty() ? "" : " ") + a;
  log_file << "$ " << cmdline << "\n";
  log_->info("processing {}: {}", job.capture_id, cmdline);

  // Everything the child needs is prepared before fork(): after it, only async-signal-safe calls.
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const std::string exe = program->string();
  const std::string workdir = partial.string();
  Fd out_r, out_w, err_r, err_w, exec_r, exec_w;
  Status st = makePipe(out_r, out_w);
  if (st.ok()) st = makePipe(err_r, err_w);
  if (st.ok()) st = makePipe(exec_r, exec_w);
  if (!st.ok()) {
    out.error = messageOf(st);
    return out;
  }
  const int devnull = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const int nice_value = config_.nice;
  const pid_t pid = ::fork();
  if (pid < 0) {
    out.error = fmt::format("fork: {}", std::strerror(errno));
    return out;
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::setpriority(PRIO_PROCESS, 0, nice_value);
    ::dup2(devnull, 0);
    ::dup2(out_w.fd, 1);
    ::dup2(err_w.fd, 2);
    if (::chdir(workdir.c_str()) != 0) {
      const int e = errno;
      (void)!::write(exec_w.fd, &e, sizeof e);
      ::_exit(127);
    }
    ::execve(exe.c_str(), argv.data(), environ);
    const int e = errno;
    (void)!::write(exec_w.fd, &e, sizeof e);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also from the parent: no race with kill(-pid)
  if (devnull >= 0) ::close(devnull);
  out_w.reset();
  err_w.reset();
  exec_w.reset();
  int exec_errno = 0;
  if (::read(exec_r.fd, &exec_errno, sizeof exec_errno) == sizeof exec_errno) {
    ::waitpid(pid, nullptr, 0);
    out.error = fmt::format("cannot run {}: {}", exe, std::strerror(exec_errno));
    fs::remove_all(partial, ec);
    finishTime();
    return out;
  }

  const auto deadline =
      t0 + std::chrono::duration_cast<Steady::duration>(std::chrono::duration<double>(config_.timeout_s));
  std::string out_buf, err_buf;
  std::deque<std::string> tail;  // last lines for the error message
  auto keep = [&](const std::string& line) {
    log_file << line << "\n";
    tail.push_back(line);
    if (tail.size() > 5) tail.pop_front();
  };
  auto drainLines = [&](std::string& buf, bool is_stdout) {
    for (size_t nl; (nl = buf.find('\n')) != std::string::npos;) {
      std::string line = buf.substr(0, nl);
      buf.erase(0, nl + 1);
      if (is_stdout) {
        if (auto p = parseProgressLine(line)) {
          progress(*p);
          log_file << line << "\n";
          continue;
        }
      }
      keep(line);
    }
  };
  bool killed_for_timeout = false, killed_for_cancel = false;
  std::optional<Steady::time_point> kill_at;
  bool out_open = true, err_open = true;
  int wstatus = 0;
  bool reaped = false;
  while (!reaped) {
    if (!kill_at) {
      if (cancel.stop_requested()) {
        killed_for_cancel = true;
        ::kill(-pid, SIGTERM);
        kill_at = Steady::now() + std::chrono::duration_cast<Steady::duration>(
                                      std::chrono::duration<double>(config_.kill_grace_s));
      } else if (Steady::now() >= deadline) {
        killed_for_timeout = true;
        ::kill(-pid, SIGTERM);
        kill_at = Steady::now() + std::chrono::duration_cast<Steady::duration>(
                                      std::chrono::duration<double>(config_.kill_grace_s));
      }
    } else if (Steady::now() >= *kill_at) {
      ::kill(-pid, SIGKILL);
    }
    pollfd fds[2];
    int n = 0;
    if (out_open) fds[n++] = {out_r.fd, POLLIN, 0};
    if (err_open) fds[n++] = {err_r.fd, POLLIN, 0};
    if (n > 0) {
      ::poll(fds, nfds_t(n), 100);
      for (int i = 0; i < n; ++i) {
        if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        char buf[4096];
        const ssize_t k = ::read(fds[i].fd, buf, sizeof buf);
        const bool is_out = fds[i].fd == out_r.fd;
        if (k <= 0) {
          (is_out ? out_open : err_open) = false;
          continue;
        }
        std::string& b = is_out ? out_buf : err_buf;
        b.append(buf, size_t(k));
        drainLines(b, is_out);
      }
    } else {
      ::usleep(100 * 1000);
    }
    const pid_t r = ::waitpid(pid, &wstatus, WNOHANG);
    if (r == pid) reaped = true;
  }
  // Whatever the child left in the pipes after exiting.
  for (auto [fd, is_out] : {std::pair{out_r.fd, true}, std::pair{err_r.fd, false}}) {
    char buf[4096];
    ssize_t k;
    ::fcntl(fd, F_SETFL, O_NONBLOCK);
    std::string& b = is_out ? out_buf : err_buf;
    while ((k = ::read(fd, buf, sizeof buf)) > 0) b.append(buf, size_t(k));
    if (!b.empty()) b += '\n';
    drainLines(b, is_out);
  }
  ::kill(-pid, SIGKILL);  // grandchildren left behind in the group
  finishTime();
  std::string tail_text;
  for (const auto& l : tail) tail_text += (tail_text.empty() ? "" : " | ") + l;
  if (WIFEXITED(wstatus)) out.exit_code = WEXITSTATUS(wstatus);
  if (WIFSIGNALED(wstatus)) out.signal = WTERMSIG(wstatus);

  if (killed_for_cancel) {
    out.state = "interrupted";
    out.error = "processing stopped: the daemon is shutting down; reprocess the capture later";
  } else if (killed_for_timeout) {
    out.error = fmt::format("processing timed out after {:.0f} s (processing.timeout_s) and was killed",
                            config_.timeout_s);
  } else if (out.signal != 0) {
    out.error =
        fmt::format("processing crashed: killed by signal {} ({})", out.signal, strsignal(out.signal));
  } else if (out.exit_code != 0) {
    out.error = fmt::format("processing exited with status {}", out.exit_code);
  } else {
    out.state = "complete";
  }
  // The raw capture must be exactly as it was.
  for (const FileEntry& f : job.raw_files) {
    auto sha = sha256File(job.capture_dir / f.path);
    if (!sha.ok() || *sha != f.sha256) {
      out.state = "failed";
      out.error = fmt::format(
          "processing altered the raw file {} (checksum no longer matches); the capture needs "
          "inspection",
          f.path);
      break;
    }
  }
  if (out.state != "complete" && !tail_text.empty()) out.error += "; last output: " + tail_text;
  log_file.close();
  Status moved = replaceDir(partial, out.state == "complete" ? done : failed);
  if (!moved.ok()) {
    out.state = "failed";
    out.error += (out.error.empty() ? "" : "; ") + messageOf(moved);
  }
  out.results_dir = out.state == "complete" ? done : failed;
  if (out.state == "complete")
    log_->info("processing {}: complete in {:.1f} s", job.capture_id, out.duration_s);
  else
    log_->warn("processing {}: {}: {}", job.capture_id, out.state, out.error);
  return out;
}

}  // namespace mvhsi::daemon
