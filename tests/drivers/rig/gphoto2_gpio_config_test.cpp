// SPDX-License-Identifier: Apache-2.0
// The example configs of the gphoto2, gpiod, gpio and manual backends load and open on the fakes, and bad
// values (no camera, no chip, an unknown widget, a mistyped key) name the file, the key and what to do.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "drivers/rig/rig.h"
#include "drivers/transport/gphoto2_camera_fake.h"
#include "drivers/transport/gpio_chip_fake.h"

namespace mvhsi::drivers {
namespace {

using ::testing::HasSubstr;

std::filesystem::path sourceDir() {
  const char* d = std::getenv("MVHSI_SOURCE_DIR");
  return d ? d : MVHSI_TEST_SOURCE_DIR;
}

FakeCameraSpec eos() {
  FakeCameraSpec s;
  s.abilities = {.model = "Canon EOS 600D",
                 .driver = "PTP",
                 .capture_image = true,
                 .config = true,
                 .delete_files = true};
  s.widgets = {fakeRadio("iso", {"100", "200", "400"}, "100"),
               fakeRadio("shutterspeed", {"1/60", "1/125"}, "1/125"),
               fakeRadio("aperture", {"5.6", "8"}, "5.6"),
               fakeRadio("imageformat", {"Large Fine JPEG", "RAW + Large Fine JPEG"}, "Large Fine JPEG")};
  return s;
}

class HardwareConfigTest : public ::testing::Test {
 protected:
  HardwareConfigTest()
      : gphoto2_(std::make_shared<FakeGphoto2>()), gpio_(std::make_shared<FakeGpio>(clock_)) {
    registerSimBackends(backends_);
    registerGphoto2GpioBackendsOn(backends_, gphoto2_, gpio_);
  }
  RigOptions options() {
    RigOptions o;
    o.clock = &clock_;
    o.backends = &backends_;
    o.other_top_level_keys = {"sequencer"};
    return o;
  }
  StatusOr<std::unique_ptr<Rig>> load(const std::string& name) {
    return loadRig(sourceDir() / "daemon/config" / name, options());
  }
  StatusOr<std::unique_ptr<Rig>> build(const std::string& yaml) {
    auto root = parseYaml(yaml, "rig.yaml");
    if (!root.ok()) return root.status();
    return buildRig(*root, "rig.yaml", ".", options());
  }
  VirtualClock clock_;
  std::shared_ptr<FakeGphoto2> gphoto2_;
  std::shared_ptr<FakeGpio> gpio_;
  BackendRegistry backends_;
};

TEST_F(HardwareConfigTest, Gphoto2ExampleOpensTheCamera) {
  auto state = gphoto2_->addCamera(eos());
  auto rig = load("gphoto2-dslr.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ((*rig)->dslr()->info().backend, "gphoto2");
  ASSERT_TRUE((*rig)->dslr()->open().ok()) << (*rig)->dslr()->open();
  EXPECT_EQ(state->widgets["iso"].value, "200");
  EXPECT_EQ(state->widgets["shutterspeed"].value, "1/60");
}

TEST_F(HardwareConfigTest, Gphoto2ExampleWithoutACameraSaysWhereAndWhat) {
  auto rig = load("gphoto2-dslr.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status();
  Status st = (*rig)->dslr()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(messageOf(st),
              HasSubstr("gphoto2-dslr.yaml:20: devices.dslr.camera: no camera found by autodetect"));
}

TEST_F(HardwareConfigTest, Gphoto2UnknownWidgetNamesTheFileAndKey) {
  FakeCameraSpec nikon = eos();
  nikon.widgets[2].name = "f-number";
  gphoto2_->addCamera(nikon);
  auto rig = load("gphoto2-dslr.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status();
  Status st = (*rig)->dslr()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(st),
              HasSubstr("gphoto2-dslr.yaml:27: devices.dslr.aperture_widget: the camera has no "
                        "config widget 'aperture'"));
}

TEST_F(HardwareConfigTest, GpiodExampleRequestsItsLines) {
  gpio_->addChip("gpiochip0", "pinctrl-bcm2711", 58);
  auto rig = load("gpiod-trigger.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status();
  Trigger* t = (*rig)->trigger();
  ASSERT_TRUE(t->open().ok()) << t->open();
  EXPECT_EQ(t->lines().size(), 4u);
  EXPECT_TRUE(gpio_->spec("gpiochip0", 22).active_low);
  EXPECT_EQ(gpio_->spec("gpiochip0", 23).bias, GpioBias::PullDown);
  EXPECT_EQ(gpio_->spec("gpiochip0", 23).edges, GpioEdges::Both);
  ASSERT_TRUE(t->pulse("dslr_shutter", std::chrono::milliseconds(5)).ok());
  EXPECT_EQ(gpio_->transitions("gpiochip0", 17).size(), 2u);
}

TEST_F(HardwareConfigTest, GpiodExampleWithoutAChipSaysWhereAndWhat) {
  auto rig = load("gpiod-trigger.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status();
  Status st = (*rig)->trigger()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st),
              HasSubstr("gpiod-trigger.yaml:26: devices.trigger.chip: no GPIO chip 'gpiochip0' (this "
                        "machine has no GPIO chip"));
}

TEST_F(HardwareConfigTest, GpioLampExampleSwitchesTheRelay) {
  gpio_->addChip("gpiochip0", "pinctrl-bcm2711", 58);
  auto rig = load("gpio-lamp.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status();
  LightSource* lamp = (*rig)->lamp();
  EXPECT_EQ(lamp->info().backend, "gpio");
  ASSERT_TRUE(lamp->open().ok());
  ASSERT_TRUE(lamp->setOutput(true).ok());
  ASSERT_EQ(gpio_->transitions("gpiochip0", 5).size(), 1u);
}

TEST_F(HardwareConfigTest, BadValuesNameTheFileAndKey) {
  const auto error = [&](const std::string& yaml) {
    auto rig = build(yaml);
    EXPECT_FALSE(rig.ok()) << yaml;
    return rig.ok() ? std::string() : messageOf(rig.status());
  };
  EXPECT_THAT(error("devices:\n  dslr: {backend: gphoto2, capture_mode: remote}\n"),
              HasSubstr("rig.yaml:2: devices.dslr.capture_mode must be one of"));
  EXPECT_THAT(error("devices:\n  dslr: {backend: gphoto2, port: 'disk:/srv/pictures'}\n"),
              HasSubstr("devices.dslr.camera is needed with port 'disk:/srv/pictures'"));
  EXPECT_THAT(error("devices:\n  dslr: {backend: gphoto2, iso_widgit: iso}\n"), HasSubstr("iso_widgit"));
  EXPECT_THAT(error("devices:\n  trigger: {backend: gpiod}\n"),
              HasSubstr("devices.trigger.lines must list the lines"));
  EXPECT_THAT(
      error("devices:\n  trigger:\n    backend: gpiod\n    lines: [{name: a, offset: 1, line: GPIO1}]\n"),
      HasSubstr("exactly one of them"));
  EXPECT_THAT(
      error("devices:\n  trigger:\n    backend: gpiod\n    lines: [{name: a, offset: 1, edges: up}]\n"),
      HasSubstr("devices.trigger.lines[0].edges must be one of"));
  EXPECT_THAT(error("devices:\n  lamp: {backend: gpio}\n"), HasSubstr("devices.lamp.offset give the line"));
  EXPECT_THAT(error("devices:\n  ol490: {backend: gpio, offset: 3}\n"),
              HasSubstr("the ol490 role needs a tunable source"));
}

TEST_F(HardwareConfigTest, AManualLampAsksThroughTheRigsPrompter) {
  struct Yes final : OperatorPrompter {
    Status ask(const OperatorRequest& r, std::optional<std::chrono::nanoseconds> timeout,
               std::stop_token) override {
      asked.push_back(r.instruction);
      timeouts.push_back(timeout);
      return OkStatus();
    }
    std::vector<std::string> asked;
    std::vector<std::optional<std::chrono::nanoseconds>> timeouts;
  };
  auto yes = std::make_shared<Yes>();
  RigOptions o = options();
  o.operator_prompter = yes;
  auto root = parseYaml(
      "devices:\n  lamp: {backend: manual, name: the ring light, warmup_ms: 10, operator_timeout_s: 300}\n",
      "rig.yaml");
  ASSERT_TRUE(root.ok());
  auto rig = buildRig(*root, "rig.yaml", ".", o);
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_FALSE((*rig)->simulated());  // an all-real rig builds no simulated world
  LightSource* lamp = (*rig)->lamp();
  ASSERT_TRUE(lamp->open().ok());
  ASSERT_TRUE(lamp->setOutput(true).ok());
  ASSERT_TRUE(lamp->waitSettled(std::chrono::seconds(5)).ok());
  EXPECT_EQ(yes->asked, std::vector<std::string>{"Switch the ring light ON, then acknowledge."});
  ASSERT_EQ(yes->timeouts.size(), 1u);
  EXPECT_EQ(yes->timeouts[0], std::chrono::nanoseconds(std::chrono::seconds(300)));
}

}  // namespace
}  // namespace mvhsi::drivers
