// SPDX-License-Identifier: Apache-2.0
// A protocol simulator served on a pseudo-terminal behind a symlink in a temporary folder, for the serial
// backends' termios tests. The link plays /dev/serial/by-id/…: it survives a replug.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>

#include "drivers/transport/pty_device_host.h"

namespace mvhsi::drivers::testing {

class PtyLink {
 public:
  PtyLink(transport::SerialDeviceSim& sim, Clock& clock, const std::string& name) : sim_(sim), clock_(clock) {
    dir_ = std::filesystem::temp_directory_path() /
           fmt::format("mvhsi-{}-{}-{}", name, ::getpid(), reinterpret_cast<uintptr_t>(this));
    std::filesystem::create_directories(dir_);
    auto host = transport::PtyDeviceHost::start(sim, clock, (dir_ / name).string());
    EXPECT_TRUE(host.ok()) << host.status();
    if (host.ok()) host_ = std::move(*host);
  }
  ~PtyLink() {
    host_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  std::string path() const { return host_ ? host_->path() : std::string("/nonexistent"); }
  void hangUp() { host_->hangUp(); }
  // The simulated device keeps its state, as a replugged USB adapter.
  void replug() {
    sim_.replug(clock_.now());
    ASSERT_TRUE(host_->replug().ok());
  }

 private:
  transport::SerialDeviceSim& sim_;
  Clock& clock_;
  std::filesystem::path dir_;
  std::unique_ptr<transport::PtyDeviceHost> host_;
};

}  // namespace mvhsi::drivers::testing
