// SPDX-License-Identifier: Apache-2.0
// Aravis' GigE Vision simulator, arv-fake-gv-camera-0.8, as a child process on 127.0.0.1 (UDP port 3956):
// a real GVCP/GVSP device over the network stack. Only one can listen on the port, so every test that starts
// one holds the ctest resource lock "aravis_fake_gv_camera". Used by the integration tests and the report
// program bench/drivers/aravis_fake_report.cpp.
#pragma once

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "tests/integration/processes.h"

namespace mvhsi::testing {

// True while some process has a UDP socket bound to 127.0.0.1:3956 (read from /proc/net/udp, so checking
// never takes the port itself).
inline bool gvcpPortBound() {
  std::ifstream udp("/proc/net/udp");
  std::string line;
  while (std::getline(udp, line))
    if (line.find(" 0100007F:0F74 ") != std::string::npos) return true;
  return false;
}

class FakeGvCamera {
 public:
  struct Options {
    int lost_per_thousand = 0;  // -r: GVSP packets dropped per thousand (leader, data and trailer alike)
    std::string serial = "GV01";
  };

  FakeGvCamera(std::filesystem::path scratch, Options options)
      : scratch_(std::move(scratch)), options_(std::move(options)) {}
  ~FakeGvCamera() { kill(); }

  // Starts the simulator and waits until its GVCP port is bound. False if it is not within `timeout` (or the
  // port is taken by a simulator this object did not start).
  bool start(std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    if (gvcpPortBound()) return false;
    ++starts_;
    std::vector<std::string> argv = {ARV_FAKE_GV_CAMERA_PATH, "-i", "127.0.0.1", "-s", options_.serial};
    if (options_.lost_per_thousand > 0) {
      argv.push_back("-r");
      argv.push_back(std::to_string(options_.lost_per_thousand));
    }
    const std::string tag = "fake-gv-" + std::to_string(starts_);
    process_ = std::make_unique<Process>(argv, scratch_ / (tag + ".out"), scratch_ / (tag + ".err"));
    return waitFor([&] { return gvcpPortBound(); }, timeout);
  }

  // SIGKILL, as a camera losing power: no GVCP goodbye.
  void kill() {
    if (!process_) return;
    process_->signal(SIGKILL);
    process_->wait(std::chrono::seconds(5));
    process_.reset();
    waitFor([] { return !gvcpPortBound(); }, std::chrono::seconds(5));
  }

  bool running() { return process_ && process_->running(); }
  // What the tests open the simulator by: its address, so Aravis talks to it directly and sends nothing
  // beyond loopback (by its id "Aravis-<serial>", Aravis would first broadcast a discovery on every
  // interface).
  static std::string address() { return "127.0.0.1"; }

 private:
  std::filesystem::path scratch_;
  Options options_;
  std::unique_ptr<Process> process_;
  int starts_ = 0;
};

}  // namespace mvhsi::testing
