// SPDX-License-Identifier: Apache-2.0
#include "daemon/processing/child_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <optional>

extern char** environ;

namespace mvhsi::daemon {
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
  int release() { return std::exchange(fd, -1); }
};

Status makePipe(Fd& r, Fd& w) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return absl::InternalError(fmt::format("pipe: {}", std::strerror(errno)));
  r.fd = p[0];
  w.fd = p[1];
  return OkStatus();
}

// Splits `buf` into complete lines for `on_line`, keeping a partial last line; stops after a line `until`
// accepts (and returns true).
bool drainLines(std::string& buf, bool is_stdout, const ChildProcess::LineFn& on_line,
                const ChildProcess::EndFn& until) {
  for (size_t nl; (nl = buf.find('\n')) != std::string::npos;) {
    std::string line = buf.substr(0, nl);
    buf.erase(0, nl + 1);
    on_line(line, is_stdout);
    if (until && until(line, is_stdout)) return true;
  }
  return false;
}

}  // namespace

StatusOr<ChildProcess> ChildProcess::start(const std::string& program, const std::vector<std::string>& args,
                                           const std::string& workdir, int nice, bool with_stdin) {
  // Everything the child needs is prepared before fork(): after it, only async-signal-safe calls.
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  Fd in_r, in_w, out_r, out_w, err_r, err_w, exec_r, exec_w;
  if (with_stdin) {
    // A socket rather than a pipe: writeLine's send(MSG_NOSIGNAL) to a child that has died is an error,
    // not a SIGPIPE for the daemon.
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
      return absl::InternalError(fmt::format("socketpair: {}", std::strerror(errno)));
    in_r.fd = sv[0];
    in_w.fd = sv[1];
    ::shutdown(in_w.fd, SHUT_RD);
  } else {
    in_r.fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  }
  MVHSI_RETURN_IF_ERROR(makePipe(out_r, out_w));
  MVHSI_RETURN_IF_ERROR(makePipe(err_r, err_w));
  MVHSI_RETURN_IF_ERROR(makePipe(exec_r, exec_w));
  const pid_t pid = ::fork();
  if (pid < 0) return absl::InternalError(fmt::format("fork: {}", std::strerror(errno)));
  if (pid == 0) {
    ::setpgid(0, 0);
    ::setpriority(PRIO_PROCESS, 0, nice);
    ::dup2(in_r.fd, 0);
    ::dup2(out_w.fd, 1);
    ::dup2(err_w.fd, 2);
    if (::chdir(workdir.c_str()) == 0) ::execve(program.c_str(), argv.data(), environ);
    const int e = errno;
    (void)!::write(exec_w.fd, &e, sizeof e);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also from the parent: no race with kill(-pid)
  in_r.reset();
  out_w.reset();
  err_w.reset();
  exec_w.reset();
  int exec_errno = 0;
  if (::read(exec_r.fd, &exec_errno, sizeof exec_errno) == sizeof exec_errno) {
    ::waitpid(pid, nullptr, 0);
    return absl::InternalError(fmt::format("cannot run {}: {}", program, std::strerror(exec_errno)));
  }
  return ChildProcess(pid, in_w.release(), out_r.release(), err_r.release());
}

ChildProcess::ChildProcess(ChildProcess&& o) noexcept
    : pid_(std::exchange(o.pid_, -1)),
      in_fd_(std::exchange(o.in_fd_, -1)),
      out_fd_(std::exchange(o.out_fd_, -1)),
      err_fd_(std::exchange(o.err_fd_, -1)),
      reaped_(o.reaped_),
      out_open_(o.out_open_),
      err_open_(o.err_open_),
      out_buf_(std::move(o.out_buf_)),
      err_buf_(std::move(o.err_buf_)) {}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !reaped_) {
    ::kill(-pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
  for (int fd : {in_fd_, out_fd_, err_fd_})
    if (fd >= 0) ::close(fd);
}

Status ChildProcess::writeLine(const std::string& line) {
  const std::string text = line + "\n";
  for (size_t done = 0; done < text.size();) {
    const ssize_t k = in_fd_ < 0 ? -1 : ::send(in_fd_, text.data() + done, text.size() - done, MSG_NOSIGNAL);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0)
      return absl::InternalError(fmt::format("cannot send a job to the worker (pid {}): {}", pid_,
                                             in_fd_ < 0 ? "it has no input" : std::strerror(errno)));
    done += size_t(k);
  }
  return OkStatus();
}

ChildExit ChildProcess::wait(Clock::time_point deadline, Clock::duration kill_grace, std::stop_token cancel,
                             const LineFn& on_line, const EndFn& until) {
  ChildExit exit;
  std::string& out_buf = out_buf_;
  std::string& err_buf = err_buf_;
  bool& out_open = out_open_;
  bool& err_open = err_open_;
  std::optional<Clock::time_point> kill_at;
  int wstatus = 0;
  if (drainLines(out_buf, true, on_line, until) || drainLines(err_buf, false, on_line, until)) {
    exit.running = true;  // the end line was already read by the previous wait
    return exit;
  }
  while (!reaped_) {
    if (!kill_at) {
      if (cancel.stop_requested() || Clock::now() >= deadline) {
        (cancel.stop_requested() ? exit.cancelled : exit.timed_out) = true;
        ::kill(-pid_, SIGTERM);
        kill_at = Clock::now() + kill_grace;
      }
    } else if (Clock::now() >= *kill_at) {
      ::kill(-pid_, SIGKILL);
    }
    pollfd fds[2];
    int n = 0;
    if (out_open) fds[n++] = {out_fd_, POLLIN, 0};
    if (err_open) fds[n++] = {err_fd_, POLLIN, 0};
    if (n > 0) {
      ::poll(fds, nfds_t(n), 100);
      for (int i = 0; i < n; ++i) {
        if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        char buf[4096];
        const ssize_t k = ::read(fds[i].fd, buf, sizeof buf);
        const bool is_out = fds[i].fd == out_fd_;
        if (k <= 0) {
          (is_out ? out_open : err_open) = false;
          continue;
        }
        std::string& b = is_out ? out_buf : err_buf;
        b.append(buf, size_t(k));
        if (drainLines(b, is_out, on_line, kill_at ? EndFn{} : until)) {
          exit.running = true;
          return exit;
        }
      }
    } else {
      ::usleep(100 * 1000);
    }
    if (::waitpid(pid_, &wstatus, WNOHANG) == pid_) reaped_ = true;
  }
  // Whatever the child left in the pipes after exiting.
  for (auto [fd, is_out] : {std::pair{out_fd_, true}, std::pair{err_fd_, false}}) {
    char buf[4096];
    ssize_t k;
    ::fcntl(fd, F_SETFL, O_NONBLOCK);
    std::string& b = is_out ? out_buf : err_buf;
    while ((k = ::read(fd, buf, sizeof buf)) > 0) b.append(buf, size_t(k));
    if (!b.empty()) b += '\n';
    drainLines(b, is_out, on_line, {});
  }
  ::kill(-pid_, SIGKILL);  // grandchildren left behind in the group
  if (WIFEXITED(wstatus)) exit.exit_code = WEXITSTATUS(wstatus);
  if (WIFSIGNALED(wstatus)) exit.signal = WTERMSIG(wstatus);
  return exit;
}

}  // namespace mvhsi::daemon
