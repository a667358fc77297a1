// SPDX-License-Identifier: Apache-2.0
#include "daemon/config/daemon_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "drivers/rig/rig.h"
#include "tests/daemon/temp_dir.h"

namespace mvhsi::daemon {
namespace {

using ::testing::HasSubstr;

StatusOr<DaemonConfig> parse(const std::string& yaml) {
  auto root = drivers::parseYaml(yaml, "rig.yaml");
  if (!root.ok()) return root.status();
  return parseDaemonConfig(*root, "rig.yaml");
}

TEST(DaemonConfigTest, DefaultsMatchThePaper) {
  auto c = parse("devices: {}\n");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->sequencer.wavelengths_nm.size(), 5u);
  EXPECT_DOUBLE_EQ(c->sequencer.exposure_min_s, 0.05);
  EXPECT_DOUBLE_EQ(c->sequencer.exposure_max_s, 1.0);
  EXPECT_EQ(c->sequencer.mode, SpectralMode::Lctf);
  EXPECT_EQ(c->processing.command.front(), "mvhsi");
}

TEST(DaemonConfigTest, SectionsAreRead) {
  auto c = parse(R"(
sequencer: {wavelengths_nm: [500, 550], exposure_s: 0.5, mode: ol490, frame_retries: 2}
storage: {reserve_mb: 10}
processing: {enabled: false, command: [/bin/echo, "{capture_dir}"], timeout_s: 5, nice: 3}
preview: {max_fps: 2}
server: {listen: "127.0.0.1:6000"}
)");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->sequencer.wavelengths_nm, (std::vector<double>{500, 550}));
  EXPECT_EQ(c->sequencer.mode, SpectralMode::Ol490);
  EXPECT_EQ(c->sequencer.frame_retries, 2);
  EXPECT_DOUBLE_EQ(c->storage.reserve_mb, 10);
  EXPECT_FALSE(c->processing.enabled);
  EXPECT_EQ(c->processing.command, (std::vector<std::string>{"/bin/echo", "{capture_dir}"}));
  EXPECT_EQ(c->processing.nice, 3);
  EXPECT_EQ(c->server.listen, "127.0.0.1:6000");
}

TEST(DaemonConfigTest, ServerAccessAndLimitsAreRead) {
  auto c = parse(R"(
server: {listen: "0.0.0.0:50051", tls_cert: tls/server.crt, tls_key: tls/server.key, tls_client_ca: tls/ca.crt,
         tokens: tokens, audit_log: /var/log/mvhsi/audit.log, max_streams: 40, max_streams_per_client: 8,
         keepalive_s: 20, keepalive_timeout_s: 5, idle_timeout_s: 60, handshake_timeout_s: 3, memory_mb: 128}
)");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->server.tls_cert, "tls/server.crt");
  EXPECT_EQ(c->server.tls_key, "tls/server.key");
  EXPECT_EQ(c->server.tls_client_ca, "tls/ca.crt");
  EXPECT_EQ(c->server.tokens, "tokens");
  EXPECT_EQ(c->server.audit_log, "/var/log/mvhsi/audit.log");
  EXPECT_EQ(c->server.max_streams, 40);
  EXPECT_EQ(c->server.max_streams_per_client, 8);
  EXPECT_DOUBLE_EQ(c->server.keepalive_s, 20);
  EXPECT_DOUBLE_EQ(c->server.idle_timeout_s, 60);
  EXPECT_EQ(c->server.memory_mb, 128);
  EXPECT_THAT(messageOf(parse("server: {max_streams: 4, max_streams_per_client: 8}\n").status()),
              HasSubstr("server.max_streams_per_client must be ≤ max_streams (4), got 8"));
  EXPECT_THAT(messageOf(parse("server: {tls: yes}\n").status()), HasSubstr("tls"));
}

TEST(DaemonConfigTest, BadValuesNameTheKey) {
  EXPECT_THAT(messageOf(parse("sequencer: {exposure_s: 5}\n").status()),
              HasSubstr("rig.yaml:1: sequencer.exposure_s must be ≤ 1, got 5"));
  EXPECT_THAT(messageOf(parse("sequencer: {mode: led}\n").status()),
              HasSubstr("sequencer.mode must be one of lctf, ol490"));
  EXPECT_THAT(messageOf(parse("sequencer: {wavelengths_nm: [500, green]}\n").status()),
              HasSubstr("sequencer.wavelengths_nm must be a list of numbers, got 'green'"));
  EXPECT_THAT(messageOf(parse("sequencer: {wavelengths_nm: 500}\n").status()), HasSubstr("non-empty list"));
  EXPECT_THAT(messageOf(parse("processing: {command: []}\n").status()),
              HasSubstr("processing.command must be a non-empty list"));
  EXPECT_THAT(messageOf(parse("processing: {nice: 40}\n").status()),
              HasSubstr("processing.nice must be ≤ 19, got 40"));
  EXPECT_THAT(messageOf(parse("storage: {reserve: 10}\n").status()),
              HasSubstr("unknown key 'storage.reserve'"));
}

// The rig calibration reaches the default processing command as `--rig <file>`; a config's own command must
// say where it goes, and a missing file is refused at start-up, not discovered after the first capture.
class DaemonConfigRigTest : public testing::TempDirTest {};

TEST_F(DaemonConfigRigTest, RigCalibrationIsGivenToTheProcessingCommand) {
  const auto rig = dir_ / "rig.yml";
  std::ofstream(rig) << "%YAML:1.0\n";

  auto c = parse("processing: {rig: calib/rig.yml}\n");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->processing.rig, "calib/rig.yml");  // resolved by mvhsid against the config's directory

  ProcessingConfig defaults;
  ASSERT_TRUE(applyProcessingRig(defaults, rig).ok());
  ASSERT_GE(defaults.command.size(), 2u);
  EXPECT_EQ(defaults.command[defaults.command.size() - 2], "--rig");
  EXPECT_EQ(defaults.command.back(), "{rig}");

  ProcessingConfig none;
  ASSERT_TRUE(applyProcessingRig(none, "").ok());
  EXPECT_EQ(none.command, ProcessingConfig::defaultCommand());

  auto own = parse("processing: {command: [mvhsi, fuse, \"{capture_dir}\", --rig, \"{rig}\"]}\n");
  ASSERT_TRUE(own.ok()) << own.status();
  ASSERT_TRUE(applyProcessingRig(own->processing, rig).ok());
  EXPECT_EQ(own->processing.command.back(), "{rig}");  // not added twice
}

// The default processing runs in the warm worker (with the rig); a command of one's own, or worker: false,
// runs a new process per capture.
TEST_F(DaemonConfigRigTest, DefaultProcessingUsesTheWarmWorker) {
  const auto rig = dir_ / "rig.yml";
  std::ofstream(rig) << "%YAML:1.0\n";
  auto c = parse("processing: {timeout_s: 60}\n");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->processing.worker_command, ProcessingConfig::defaultWorkerCommand());
  ASSERT_TRUE(applyProcessingRig(c->processing, rig).ok());
  EXPECT_EQ(c->processing.worker_command.back(), "{rig}");

  auto off = parse("processing: {worker: false}\n");
  ASSERT_TRUE(off.ok()) << off.status();
  EXPECT_TRUE(off->processing.worker_command.empty());
  auto own = parse("processing: {command: [mvhsi, fuse, \"{capture_dir}\", --rig, \"{rig}\"]}\n");
  ASSERT_TRUE(own.ok()) << own.status();
  EXPECT_TRUE(own->processing.worker_command.empty());
}

TEST_F(DaemonConfigRigTest, RigCalibrationMistakesAreClearErrors) {
  const auto rig = dir_ / "rig.yml";
  std::ofstream(rig) << "%YAML:1.0\n";

  ProcessingConfig missing;
  const Status gone = applyProcessingRig(missing, dir_ / "nope.yml");
  EXPECT_THAT(messageOf(gone), HasSubstr("nope.yml does not exist"));
  EXPECT_THAT(messageOf(gone), HasSubstr("mvhsi calibrate stereo"));

  ProcessingConfig directory;
  EXPECT_THAT(messageOf(applyProcessingRig(directory, dir_)), HasSubstr("is not a regular file"));

  // mvhsid --no-processing: the calibration is not used, so a missing one does not stop the daemon.
  ProcessingConfig off;
  off.enabled = false;
  EXPECT_TRUE(applyProcessingRig(off, dir_ / "nope.yml").ok());

  auto own = parse("processing: {command: [/bin/echo, \"{capture_dir}\"]}\n");
  ASSERT_TRUE(own.ok());
  EXPECT_THAT(messageOf(applyProcessingRig(own->processing, rig)), HasSubstr("does not use {rig}"));

  auto needs = parse("processing: {command: [mvhsi, fuse, --rig, \"{rig}\"]}\n");
  ASSERT_TRUE(needs.ok());
  EXPECT_THAT(messageOf(applyProcessingRig(needs->processing, "")),
              HasSubstr("uses {rig} but no rig calibration"));
}

}  // namespace
}  // namespace mvhsi::daemon
