// SPDX-License-Identifier: Apache-2.0
// Child processes for end-to-end tests: the real mvhsid and mvhsictl binaries, output captured to files,
// every wait bounded.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace mvhsi::testing {

namespace fs = std::filesystem;

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A started process; its stdout/stderr go to files.
class Process {
 public:
  Process(const std::vector<std::string>& argv, const fs::path& out, const fs::path& err)
      : out_(out), err_(err) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process() {
    if (running()) {
      ::kill(pid_, SIGKILL);
      wait(std::chrono::seconds(5));
    }
  }
  pid_t pid() const { return pid_; }
  bool running() {
    if (pid_ <= 0 || status_) return false;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      status_ = st;
      return false;
    }
    return true;
  }
  // Exit status (WEXITSTATUS, or 128+signal), std::nullopt if still running after `timeout`.
  std::optional<int> wait(std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (running() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (!status_) return std::nullopt;
    return WIFEXITED(*status_) ? WEXITSTATUS(*status_) : 128 + WTERMSIG(*status_);
  }
  void signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  std::string out() const { return slurp(out_); }
  std::string err() const { return slurp(err_); }

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  fs::path out_, err_;
};

struct Result {
  int code = -1;
  std::string out, err;
};

// Runs a command to completion (bounded).
inline Result run(const std::vector<std::string>& argv, const fs::path& scratch,
                  std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
  static int n = 0;
  const fs::path out = scratch / ("cmd" + std::to_string(++n) + ".out");
  const fs::path err = scratch / ("cmd" + std::to_string(n) + ".err");
  Process p(argv, out, err);
  Result r;
  auto code = p.wait(timeout);
  r.code = code.value_or(-1);
  r.out = p.out();
  r.err = p.err();
  return r;
}

// Waits until `pred` holds (polling), false after `timeout`.
template <typename F>
bool waitFor(F&& pred, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

// A fresh directory for the running test's files and processes' output: <tmp>/<prefix><test>-<pid>.
inline fs::path freshTestDir(const std::string& prefix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir =
      fs::temp_directory_path() / (prefix + std::string(info->name()) + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A started mvhsid and the address it listens on.
struct Daemon {
  std::unique_ptr<Process> process;
  std::string server;  // "127.0.0.1:<port>"; empty when it did not come up (process->err() says why)
};

// mvhsid with `config` on a loopback port the kernel picks (--port-file <dir>/port), data under `data`, its
// output in <dir>/mvhsid.{out,err}; waits up to 20 s for the port.
inline Daemon startMvhsid(const std::string& exe, const fs::path& config, const fs::path& data,
                          const fs::path& dir) {
  Daemon d;
  const fs::path port = dir / "port";
  std::error_code ec;
  fs::remove(port, ec);
  d.process = std::make_unique<Process>(
      std::vector<std::string>{exe, "--config", config.string(), "--listen", "127.0.0.1:0", "--data",
                               data.string(), "--port-file", port.string()},
      dir / "mvhsid.out", dir / "mvhsid.err");
  if (waitFor([&] { return fs::exists(port) || !d.process->running(); }, std::chrono::seconds(20)) &&
      d.process->running())
    d.server = "127.0.0.1:" + std::to_string(std::stoi(slurp(port)));
  return d;
}

}  // namespace mvhsi::testing
