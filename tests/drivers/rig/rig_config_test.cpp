// SPDX-License-Identifier: Apache-2.0
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "drivers/rig/rig.h"

namespace mvhsi::drivers {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::filesystem::path sourceDir() {
  const char* d = std::getenv("MVHSI_SOURCE_DIR");
  return d ? d : MVHSI_TEST_SOURCE_DIR;
}

class RigConfigTest : public ::testing::Test {
 protected:
  StatusOr<std::unique_ptr<Rig>> build(const std::string& yaml) {
    auto root = parseYaml(yaml, "rig.yaml");
    if (!root.ok()) return root.status();
    RigOptions o;
    o.clock = &clock_;
    o.other_top_level_keys = {"sequencer"};
    return buildRig(*root, "rig.yaml", ".", o);
  }
  std::string error(const std::string& yaml) {
    auto rig = build(yaml);
    EXPECT_FALSE(rig.ok()) << yaml;
    if (rig.ok()) return "";
    EXPECT_EQ(rig.status().code(), absl::StatusCode::kInvalidArgument) << rig.status();
    return messageOf(rig.status());
  }
  VirtualClock clock_;
};

TEST_F(RigConfigTest, DefaultSimulatedRigLoadsWithEveryRole) {
  RigOptions o;
  o.clock = &clock_;
  o.other_top_level_keys = {"sequencer", "storage", "processing", "preview", "server"};
  auto rig = loadRig(sourceDir() / "daemon/config/sim-rig.yaml", o);
  ASSERT_TRUE(rig.ok()) << rig.status();
  Rig& r = **rig;
  EXPECT_EQ(r.name(), "simulated-rig");
  EXPECT_EQ(roleNames(r.roles()), "dslr, ccd, lctf, ol490, lamp, trigger");
  ASSERT_NE(r.dslr(), nullptr);
  EXPECT_EQ(r.dslr()->imageSize(), cv::Size(4288, 2848));
  EXPECT_EQ(r.ccd()->sensorSize(), cv::Size(1344, 1024));
  EXPECT_DOUBLE_EQ(r.lctf()->range().min_nm, 400);
  EXPECT_DOUBLE_EQ(r.lctf()->range().fwhm_nm, 7);
  EXPECT_TRUE(r.ol490()->range().tunable);
  EXPECT_DOUBLE_EQ(r.ol490()->range().resolution_nm, 2);
  EXPECT_FALSE(r.lamp()->range().tunable);
  EXPECT_TRUE(r.simulated());
  EXPECT_EQ(r.rendererName(), defaultRendererName());
  EXPECT_EQ(r.configSha256().size(), 64u);
  ASSERT_TRUE(r.openAll().ok());
  EXPECT_EQ(r.ccd()->state(), DeviceState::Ready);
}

TEST_F(RigConfigTest, ParametersReachTheDevices) {
  auto rig = build(R"(
rig: {name: bench}
simulation: {renderer: synthetic, seed: 3, scene: blank, scene_params: {reflectance: 0.3}}
devices:
  ccd: {backend: sim, width: 640, height: 480, readout_ms: 0, exposure_s: 0.5}
  lctf: {backend: sim, settle_ms: 120}
  trigger:
    backend: sim
    lines:
      - {name: go, direction: output}
      - {name: done, direction: input}
)");
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ((*rig)->ccd()->sensorSize(), cv::Size(640, 480));
  EXPECT_DOUBLE_EQ((*rig)->ccd()->settings().exposure_s, 0.5);
  EXPECT_EQ((*rig)->lctf()->typicalSettle(), std::chrono::milliseconds(120));
  EXPECT_EQ((*rig)->trigger()->lines().size(), 2u);
  EXPECT_EQ((*rig)->world()->renderer().sceneName(), "blank");
  EXPECT_EQ((*rig)->dslr(), nullptr);  // roles are optional
}

TEST_F(RigConfigTest, ZeroLatencyAppliesToEveryDevice) {
  auto rig = build("simulation: {zero_latency: true}\ndevices: {lctf: {backend: sim}}\n");
  ASSERT_TRUE(rig.ok());
  EXPECT_EQ((*rig)->lctf()->typicalSettle(), std::chrono::nanoseconds::zero());
}

TEST_F(RigConfigTest, UnknownRoleNamesTheKnownOnes) {
  EXPECT_THAT(
      error("devices:\n  camera: {backend: sim}\n"),
      AllOf(HasSubstr("rig.yaml:2"), HasSubstr("unknown role 'camera'"), HasSubstr("dslr, ccd, lctf")));
}

TEST_F(RigConfigTest, UnknownOrMissingBackend) {
  EXPECT_THAT(error("devices:\n  ccd: {backend: dcam}\n"),
              AllOf(HasSubstr("rig.yaml:2: devices.ccd.backend"), HasSubstr("'dcam' is not a known backend"),
                    HasSubstr("known for a frame_camera: "), HasSubstr("sim"), HasSubstr("v4l2")));
  EXPECT_THAT(error("devices:\n  ccd: {width: 10}\n"), HasSubstr("devices.ccd.backend is missing"));
}

TEST_F(RigConfigTest, MisspelledParameterIsRejectedWithTheKnownOnes) {
  EXPECT_THAT(error("devices:\n  lctf:\n    backend: sim\n    setle_ms: 50\n"),
              AllOf(HasSubstr("rig.yaml:4: unknown key 'devices.lctf.setle_ms'"), HasSubstr("settle_ms")));
}

TEST_F(RigConfigTest, BadValuesNameFileLineKeyAndValue) {
  EXPECT_THAT(error("devices:\n  lctf:\n    backend: sim\n    settle_ms: -5\n"),
              HasSubstr("rig.yaml:4: devices.lctf.settle_ms must be ≥ 0, got -5"));
  EXPECT_THAT(error("devices:\n  ccd: {backend: sim, readout_ms: fast}\n"),
              HasSubstr("devices.ccd.readout_ms must be a number, got 'fast'"));
  EXPECT_THAT(error("devices:\n  ccd: {backend: sim, bit_depth: 14}\n"),
              HasSubstr("devices.ccd.bit_depth must be 12 or 16, got 14"));
  EXPECT_THAT(error("devices:\n  lctf: {backend: sim, min_nm: 700, max_nm: 500}\n"),
              HasSubstr("devices.lctf.max_nm must exceed min_nm (700), got 500"));
  EXPECT_THAT(
      error("devices:\n  ccd: {backend: sim, sim_fault: explode}\n"),
      HasSubstr("devices.ccd.sim_fault must be one of none, timeout, disconnect, bad_frame, got 'explode'"));
  EXPECT_THAT(error("devices:\n  ol490: {backend: sim, type: broadband}\n"),
              HasSubstr("devices.ol490.type must be 'tunable'"));
  EXPECT_THAT(error("devices:\n  trigger: {backend: sim, lines: [{direction: output}]}\n"),
              HasSubstr("devices.trigger.lines[0].name is required"));
}

TEST_F(RigConfigTest, SyntaxErrorsAndStructureErrors) {
  EXPECT_THAT(error("devices:\n  ccd: {backend: sim\n"),
              AllOf(HasSubstr("rig.yaml:"), HasSubstr("YAML syntax error")));
  EXPECT_THAT(error("- a\n- b\n"), HasSubstr("top level must be a mapping"));
  EXPECT_THAT(error("rig: {name: x}\n"), HasSubstr("'devices' must map roles"));
  EXPECT_THAT(error("devices: {ccd: {backend: sim}}\nsequenser: {}\n"),
              AllOf(HasSubstr("rig.yaml:2: unknown key 'sequenser'"), HasSubstr("sequencer")));
  EXPECT_THAT(error("simulation: {renderer: magic}\ndevices: {ccd: {backend: sim}}\n"),
              HasSubstr("simulation.renderer must be one of"));
}

TEST_F(RigConfigTest, RigRendererRequestedButNotBuiltSaysSo) {
  if (builtinRenderers().has("rig")) GTEST_SKIP() << "this build has the physically based renderer";
  auto rig = build("simulation: {renderer: rig}\ndevices: {ccd: {backend: sim}}\n");
  ASSERT_FALSE(rig.ok());
  EXPECT_EQ(rig.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(rig.status()), HasSubstr("mvhsi_sim_rig_renderer was not built"));
}

TEST_F(RigConfigTest, MissingFileNamesThePath) {
  RigOptions o;
  o.clock = &clock_;
  auto rig = loadRig("/nonexistent/rig.yaml", o);
  ASSERT_FALSE(rig.ok());
  EXPECT_EQ(rig.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(rig.status()), HasSubstr("/nonexistent/rig.yaml"));
}

}  // namespace
}  // namespace mvhsi::drivers
