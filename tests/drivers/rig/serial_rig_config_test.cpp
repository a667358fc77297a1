// SPDX-License-Identifier: Apache-2.0
// The serial backends in the rig config: keys reach the devices, bad values name file, line and key, the
// example configs load, a mixed rig opens against the protocol simulators on pseudo-terminals, and the
// ol490 backend is refused with its reason.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "drivers/light_source/cornerstone_device_sim.h"
#include "drivers/rig/rig.h"
#include "drivers/tunable_filter/kurios_device_sim.h"
#include "drivers/tunable_filter/varispec_device_sim.h"
#include "tests/drivers/serial_test_support.h"

namespace mvhsi::drivers {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using namespace std::chrono_literals;

std::filesystem::path sourceDir() {
  const char* d = std::getenv("MVHSI_SOURCE_DIR");
  return d ? d : MVHSI_TEST_SOURCE_DIR;
}

class SerialRigConfig : public ::testing::Test {
 protected:
  StatusOr<std::unique_ptr<Rig>> build(const std::string& devices) {
    const std::string yaml = "simulation: {renderer: synthetic}\ndevices:\n" + devices;
    auto root = parseYaml(yaml, "rig.yaml");
    if (!root.ok()) return root.status();
    RigOptions o;
    o.clock = &clock_;
    return buildRig(*root, "rig.yaml", ".", o);
  }
  std::string error(const std::string& devices) {
    auto rig = build(devices);
    EXPECT_FALSE(rig.ok()) << devices;
    if (rig.ok()) return "";
    EXPECT_EQ(rig.status().code(), absl::StatusCode::kInvalidArgument) << rig.status();
    return messageOf(rig.status());
  }
  SteadyClock clock_;
};

TEST_F(SerialRigConfig, ExampleConfigsLoad) {
  for (const char* name : {"varispec-lctf.yaml", "kurios-lctf.yaml", "cornerstone-source.yaml"}) {
    auto root = loadYamlFile(sourceDir() / "daemon/config" / name);
    ASSERT_TRUE(root.ok()) << root.status();
    // The scene belongs to the physically based renderer, which takes seconds to load it: not under test.
    (*root)["simulation"]["scene"] = "";
    RigOptions o;
    o.clock = &clock_;
    o.renderer_override = "synthetic";
    o.other_top_level_keys = {"sequencer", "storage", "processing", "preview", "server"};
    auto rig = buildRig(*root, name, sourceDir() / "daemon/config", o);
    ASSERT_TRUE(rig.ok()) << name << ": " << rig.status();
    EXPECT_FALSE((*rig)->lctf() == nullptr && (*rig)->ol490() == nullptr);
  }
}

TEST_F(SerialRigConfig, PortIsRequired) {
  EXPECT_THAT(error("  lctf: {backend: varispec}\n"),
              AllOf(HasSubstr("rig.yaml:3: devices.lctf.port is required"), HasSubstr("/dev/serial/by-id")));
}

TEST_F(SerialRigConfig, BadValuesNameTheKey) {
  EXPECT_THAT(error("  lctf: {backend: varispec, port: /dev/ttyUSB0, baud: 19200}\n"),
              AllOf(HasSubstr("devices.lctf.baud"), HasSubstr("9600"), HasSubstr("115200")));
  EXPECT_THAT(error("  lctf: {backend: kurios, port: /dev/ttyACM0}\n"),
              AllOf(HasSubstr("devices.lctf.fwhm_nm is required"), HasSubstr("data sheet")));
  EXPECT_THAT(error("  lctf: {backend: kurios, port: /dev/ttyACM0, fwhm_nm: 20, bandwidth: ultra}\n"),
              HasSubstr("devices.lctf.bandwidth must be one of wide, medium, narrow"));
  EXPECT_THAT(error("  lamp: {backend: cornerstone, port: /dev/ttyS0, bandwidth_nm: 10}\n"),
              HasSubstr("under the ol490 role"));
  EXPECT_THAT(error("  ol490: {backend: cornerstone, port: /dev/ttyS0, bandwidth_nm: 10, line_end: cr}\n"),
              HasSubstr("devices.ol490.line_end must be one of lf, crlf"));
  EXPECT_THAT(error("  lctf: {backend: varispec, port: /dev/ttyUSB0, prot: 1}\n"),
              AllOf(HasSubstr("unknown key 'devices.lctf.prot'"), HasSubstr("settle_ms")));
}

TEST_F(SerialRigConfig, Ol490BackendIsRefusedWithTheAlternatives) {
  EXPECT_THAT(error("  ol490: {backend: ol490}\n"),
              AllOf(HasSubstr("rig.yaml:3: devices.ol490.backend"), HasSubstr("no public wire protocol"),
                    HasSubstr("backend: sim"), HasSubstr("backend: cornerstone"), HasSubstr("ol490.md")));
}

TEST_F(SerialRigConfig, MissingPortIsReportedAtOpenWithTheKeyToFix) {
  auto rig = build("  lctf: {backend: varispec, port: /dev/serial/by-id/no-such-filter}\n");
  ASSERT_TRUE(rig.ok()) << rig.status();
  Status st = (*rig)->lctf()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), AllOf(HasSubstr("lctf (varispec): rig.yaml:3: devices.lctf.port"),
                                   HasSubstr("no-such-filter"), HasSubstr("ls /dev/serial/by-id/")));
  EXPECT_EQ((*rig)->lctf()->state(), DeviceState::Disconnected);
}

TEST_F(SerialRigConfig, SilentDeviceIsReportedAtOpenWithTheKeyToFix) {
  VarispecDeviceSim sim;
  sim.faults().mute(true);
  testing::PtyLink pty(sim, clock_, "ttySILENT");
  auto rig =
      build(fmt::format("  lctf: {{backend: varispec, port: {}, answer_timeout_ms: 100}}\n", pty.path()));
  ASSERT_TRUE(rig.ok()) << rig.status();
  Status st = (*rig)->lctf()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable) << st;
  EXPECT_THAT(messageOf(st), AllOf(HasSubstr("rig.yaml:3: devices.lctf.port"), HasSubstr("no answer"),
                                   HasSubstr("powered"), HasSubstr("baud")));
}

TEST_F(SerialRigConfig, MixedRigOpensAgainstTheSimulators) {
  VarispecDeviceSim varispec(VarispecSimConfig{.min_nm = 420, .max_nm = 700});
  CornerstoneDeviceSim cornerstone(CornerstoneSimConfig{.move_base = 10ms, .move_ms_per_nm = 0.1});
  testing::PtyLink lctf_pty(varispec, clock_, "ttyLCTF");
  testing::PtyLink mono_pty(cornerstone, clock_, "ttyMONO");
  auto rig =
      build(fmt::format("  ccd: {{backend: sim, zero_latency: true}}\n"
                        "  lctf: {{backend: varispec, port: {}, fwhm_nm: 10, settle_ms: 5}}\n"
                        "  ol490: {{backend: cornerstone, port: {}, bandwidth_nm: 8, min_nm: 400, max_nm: "
                        "700, shutter_ms: 1}}\n",
                        lctf_pty.path(), mono_pty.path()));
  ASSERT_TRUE(rig.ok()) << rig.status();
  Rig& r = **rig;
  ASSERT_TRUE(r.openAll().ok());
  EXPECT_EQ(r.lctf()->info().backend, "varispec");
  EXPECT_EQ(r.lctf()->range().min_nm, 420);  // from the controller
  EXPECT_EQ(r.lctf()->range().fwhm_nm, 10);
  EXPECT_EQ(r.ol490()->info().backend, "cornerstone");
  EXPECT_EQ(r.ol490()->range().resolution_nm, 8);
  ASSERT_TRUE(r.lctf()->setWavelength(560).ok());
  ASSERT_TRUE(r.lctf()->waitSettled(2s).ok());
  EXPECT_EQ(varispec.wavelengthNm(), 560);
  ASSERT_TRUE(r.ol490()->setBand(560, 8).ok());
  ASSERT_TRUE(r.ol490()->setOutput(true).ok());
  ASSERT_TRUE(r.ol490()->waitSettled(3s).ok());
  EXPECT_EQ(cornerstone.wavelengthNm(), 560);
  EXPECT_TRUE(cornerstone.shutterOpen());
  r.closeAll();
  EXPECT_FALSE(cornerstone.shutterOpen());  // closing leaves the light off
}

TEST_F(SerialRigConfig, KuriosKeysReachTheDevice) {
  KuriosDeviceSim sim({}, clock_.now() - 1h);
  testing::PtyLink pty(sim, clock_, "ttyKURIOS");
  auto rig = build(
      fmt::format("  lctf: {{backend: kurios, port: {}, fwhm_nm: 12, bandwidth: narrow}}\n", pty.path()));
  ASSERT_TRUE(rig.ok()) << rig.status();
  ASSERT_TRUE((*rig)->lctf()->open().ok());
  EXPECT_EQ(sim.bandwidth(), 8);
  EXPECT_EQ((*rig)->lctf()->range().fwhm_nm, 12);
  EXPECT_EQ((*rig)->lctf()->range().max_nm, 730);
}

}  // namespace
}  // namespace mvhsi::drivers
