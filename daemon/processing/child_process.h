// SPDX-License-Identifier: Apache-2.0
// A supervised child process for the processing runner: its own process group, niced, stdin from
// /dev/null, stdout and stderr read line by line; on a deadline or a cancel request the group gets SIGTERM,
// then SIGKILL after a grace period. Whatever is left of the group when the child exits is killed too.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/status.h"

namespace mvhsi::daemon {

struct ChildExit {
  int exit_code = -1;  // when it exited
  int signal = 0;      // when it was killed
  bool timed_out = false;
  bool cancelled = false;
  bool running = false;  // wait() returned at the end line it was given; the child goes on
};

class ChildProcess {
 public:
  using Clock = std::chrono::steady_clock;
  // One line of output (without its newline); `is_stdout` tells the stream.
  using LineFn = std::function<void(const std::string& line, bool is_stdout)>;

  // Whether a line ends the wait (the child goes on running).
  using EndFn = std::function<bool(const std::string& line, bool is_stdout)>;

  // Runs `program` (an absolute path) with `argv` (argv[0] included) in `workdir` at niceness `nice`; its
  // stdin is /dev/null, or with `with_stdin` a pipe that writeLine() feeds (a worker taking jobs).
  // Internal naming what failed when the pipes or fork fail, or when the program cannot be executed.
  static StatusOr<ChildProcess> start(const std::string& program, const std::vector<std::string>& argv,
                                      const std::string& workdir, int nice, bool with_stdin = false);
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&&) = delete;
  ChildProcess(const ChildProcess&) = delete;
  ~ChildProcess();

  // Hands every output line to `on_line` until the child exits (and the pipes are drained) or, with
  // `until`, until a line for which it is true (that line included; the exit then says `running`). On the
  // deadline or a cancel request the child's group is stopped as described above.
  ChildExit wait(Clock::time_point deadline, Clock::duration kill_grace, std::stop_token cancel,
                 const LineFn& on_line, const EndFn& until = {});
  // One line (a newline is added) on the child's stdin; Internal when it is closed or the child is gone.
  Status writeLine(const std::string& line);
  bool exited() const { return reaped_; }
  pid_t pid() const { return pid_; }

 private:
  ChildProcess(pid_t pid, int in_fd, int out_fd, int err_fd)
      : pid_(pid), in_fd_(in_fd), out_fd_(out_fd), err_fd_(err_fd) {}
  pid_t pid_ = -1;
  int in_fd_ = -1, out_fd_ = -1, err_fd_ = -1;
  bool reaped_ = false;
  bool out_open_ = true, err_open_ = true;
  std::string out_buf_, err_buf_;  // partial lines, kept from one wait() to the next
};

}  // namespace mvhsi::daemon
