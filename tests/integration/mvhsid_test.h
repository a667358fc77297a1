// SPDX-License-Identifier: Apache-2.0
// The fixture the end-to-end tests share: a fresh directory per test, the real mvhsid started on a config
// there, the real mvhsictl pointed at it, and the JSON event lines a background `mvhsictl --json` printed.
#pragma once

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/atomic_file.h"
#include "tests/integration/processes.h"

namespace mvhsi::testing {

// The JSON objects of `mvhsictl --json` output, one a line; other lines, and a last line still half written
// by a process that is running, are left out.
inline std::vector<nlohmann::json> jsonLines(const std::string& text) {
  std::vector<nlohmann::json> out;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) {
    if (line.empty() || line[0] != '{') continue;
    nlohmann::json e = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (!e.is_discarded()) out.push_back(std::move(e));
  }
  return out;
}

class MvhsidTest : public ::testing::Test {
 protected:
  explicit MvhsidTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    dir_ = freshTestDir(prefix_);
    data_ = dir_ / "data";
  }
  void TearDown() override {
    daemon_.reset();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  void startDaemonWith(const std::string& config) {
    ASSERT_TRUE(writeFileAtomic(dir_ / "rig.yaml", config).ok());
    Daemon d = startMvhsid(MVHSID_PATH, dir_ / "rig.yaml", data_, dir_);
    daemon_ = std::move(d.process);
    ASSERT_FALSE(d.server.empty()) << daemon_->err();
    server_ = d.server;
  }
  std::vector<std::string> ctl(std::vector<std::string> args) {
    args.insert(args.begin(), {MVHSICTL_PATH, "--server", server_, "--timeout", "20"});
    return args;
  }
  Result mvhsictl(std::vector<std::string> args) { return run(ctl(std::move(args)), dir_); }
  // The JSON event lines written so far by a background `mvhsictl --json capture`.
  static std::vector<nlohmann::json> events(const Process& p) { return jsonLines(p.out()); }

  fs::path dir_, data_;
  std::string server_;
  std::unique_ptr<Process> daemon_;

 private:
  std::string prefix_;
};

}  // namespace mvhsi::testing
