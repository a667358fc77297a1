// SPDX-License-Identifier: Apache-2.0
// Gphoto2StillCamera's protocol and state logic through the FakeGphoto2 seam: widgets, the files of a shot
// (capture + FileAdded, trigger), raw kept byte for byte, delete from card, the K-x override, and the errors
// for no camera, an unknown widget, unsupported capture and a camera that vanishes.
#include "drivers/still_camera/gphoto2_still_camera.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <future>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "drivers/transport/gphoto2_camera_fake.h"
#include "drivers/transport/usb_device_fake.h"

namespace mvhsi::drivers {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::vector<uint8_t> jpegOf(cv::Size size, cv::Scalar bgr) {
  std::vector<uint8_t> out;
  cv::imencode(".jpg", cv::Mat(size, CV_8UC3, bgr), out);
  return out;
}

// A PTP camera as ptp2 presents a Canon: radio widgets, capture returning the CR2 and the JPEG as an event.
FakeCameraSpec canon() {
  FakeCameraSpec s;
  s.abilities = {.model = "Canon EOS 600D",
                 .driver = "PTP",
                 .capture_image = true,
                 .trigger_capture = true,
                 .capture_preview = true,
                 .config = true,
                 .delete_files = true};
  s.port = "usb:001,007";
  s.widgets = {
      fakeRadio("iso", {"Auto", "100", "200", "400", "800", "1600", "3200", "6400"}, "Auto"),
      fakeRadio("shutterspeed", {"bulb", "30", "2", "1", "0.5", "1/4", "1/15", "1/60", "1/125", "1/4000"},
                "1/60"),
      fakeRadio("aperture", {"3.5", "4", "5.6", "8", "11", "16", "22"}, "5.6"),
      fakeRadio("imageformat", {"Large Fine JPEG", "RAW + Large Fine JPEG", "RAW"}, "Large Fine JPEG")};
  s.files_per_format = {
      {"Large Fine JPEG", {"JPG"}}, {"RAW + Large Fine JPEG", {"CR2", "JPG"}}, {"RAW", {"CR2"}}};
  s.jpeg = jpegOf({64, 48}, {10, 120, 240});
  s.raw = {'I', 'I', '*', 0, 0x10, 0, 0, 0, 'C', 'R', 2, 0, 42};
  s.preview = jpegOf({32, 24}, {0, 0, 255});
  return s;
}

Gphoto2StillCameraConfig canonConfig() {
  Gphoto2StillCameraConfig c;
  c.format_jpeg = "Large Fine JPEG";
  c.format_raw = "RAW + Large Fine JPEG";
  c.initial = {.iso = 400, .shutter_s = 1.0 / 125, .aperture_f = 8, .raw = false};
  c.where = {{"camera", "dslr.yaml:5: devices.dslr.camera"},
             {"port", "dslr.yaml:6: devices.dslr.port"},
             {"aperture_widget", "dslr.yaml:9: devices.dslr.aperture_widget"},
             {"format_raw", "dslr.yaml:12: devices.dslr.format_raw"},
             {"capture_mode", "dslr.yaml:7: devices.dslr.capture_mode"}};
  return c;
}

class Gphoto2StillCameraTest : public ::testing::Test {
 protected:
  Gphoto2StillCameraTest() : lib_(std::make_shared<FakeGphoto2>()), usb_(std::make_shared<FakeUsbBus>()) {}
  std::unique_ptr<Gphoto2StillCamera> make(Gphoto2StillCameraConfig c = canonConfig()) {
    return std::make_unique<Gphoto2StillCamera>(std::move(c), lib_, usb_, clock_);
  }
  VirtualClock clock_;
  std::shared_ptr<FakeGphoto2> lib_;
  std::shared_ptr<FakeUsbBus> usb_;
};

TEST_F(Gphoto2StillCameraTest, OpenAppliesTheInitialSettingsThroughTheWidgets) {
  auto cam_state = lib_->addCamera(canon());
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(cam->state(), DeviceState::Ready);
  EXPECT_EQ(cam_state->widgets["iso"].value, "400");
  EXPECT_EQ(cam_state->widgets["shutterspeed"].value, "1/125");
  EXPECT_EQ(cam_state->widgets["aperture"].value, "8");
  EXPECT_EQ(std::get<std::string>(*cam->properties().get("camera_model")), "Canon EOS 600D");
  EXPECT_EQ(std::get<std::string>(*cam->properties().get("port")), "usb:001,007");
}

TEST_F(Gphoto2StillCameraTest, ConfigureSnapsToTheCamerasChoicesAndReportsThem) {
  auto cam_state = lib_->addCamera(canon());
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  auto s = cam->configure({.iso = 500, .shutter_s = 0.3, .aperture_f = 6.0, .raw = false});
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->iso, 400);
  EXPECT_DOUBLE_EQ(s->shutter_s, 0.25);
  EXPECT_DOUBLE_EQ(s->aperture_f, 5.6);
  EXPECT_EQ(cam->settings().iso, 400);
  auto bad = cam->configure({.iso = 51200, .shutter_s = 0.3, .aperture_f = 6.0});
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(messageOf(bad.status()), HasSubstr("dslr (gphoto2): ISO 51200 outside what the camera offers"));
}

TEST_F(Gphoto2StillCameraTest, JpegCaptureDecodesAndKeepsTheFile) {
  auto cam_state = lib_->addCamera(canon());
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  auto img = cam->capture();
  ASSERT_TRUE(img.ok()) << img.status();
  ASSERT_EQ(img->rgb.size(), cv::Size(64, 48));
  EXPECT_EQ(img->rgb.type(), CV_8UC3);
  EXPECT_NEAR(img->rgb.at<cv::Vec3b>(20, 30)[2], 240, 4);  // B,G,R order in memory
  ASSERT_EQ(img->camera_files.size(), 1u);
  EXPECT_EQ(img->camera_files[0].name, "IMG_0001.JPG");
  EXPECT_EQ(img->camera_files[0].mime_type, "image/jpeg");
  EXPECT_EQ(img->camera_files[0].bytes, cam_state->spec.jpeg);
  EXPECT_EQ(img->settings.iso, 400);
  EXPECT_EQ(cam->imageSize(), cv::Size(64, 48));
  EXPECT_EQ(cam_state->card.size(), 1u);  // delete_from_card is off
  EXPECT_EQ(cam->state(), DeviceState::Ready);
}

TEST_F(Gphoto2StillCameraTest, ExposeLeavesThePictureOnTheCardUntilDownload) {
  auto cam_state = lib_->addCamera(canon());
  auto cam = make();
  EXPECT_EQ(cam->download().status().code(), absl::StatusCode::kFailedPrecondition);  // not open
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(cam->download().status().code(), absl::StatusCode::kFailedPrecondition);  // nothing exposed
  ASSERT_TRUE(cam->expose().ok());
  EXPECT_EQ(cam_state->card.size(), 1u);  // shot, not yet fetched
  auto again = cam->expose();
  EXPECT_EQ(again.code(), absl::StatusCode::kFailedPrecondition) << again;
  EXPECT_THAT(messageOf(again), HasSubstr("not been downloaded"));
  auto img = cam->download();
  ASSERT_TRUE(img.ok()) << img.status();
  EXPECT_EQ(img->camera_files[0].name, "IMG_0001.JPG");
  EXPECT_EQ(cam->state(), DeviceState::Ready);
  EXPECT_EQ(cam->download().status().code(), absl::StatusCode::kFailedPrecondition);  // taken once
  ASSERT_TRUE(cam->expose().ok());
  cam->close();  // a pending picture does not survive the session
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(cam->download().status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(Gphoto2StillCameraTest, RawPlusJpegKeepsTheRawFileByteForByteAndDeletesFromTheCard) {
  auto cam_state = lib_->addCamera(canon());
  Gphoto2StillCameraConfig c = canonConfig();
  c.initial.raw = true;
  c.delete_from_card = true;
  auto cam = make(c);
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(cam_state->widgets["imageformat"].value, "RAW + Large Fine JPEG");
  auto img = cam->capture();
  ASSERT_TRUE(img.ok()) << img.status();
  ASSERT_EQ(img->camera_files.size(), 2u);
  EXPECT_EQ(img->camera_files[0].name, "IMG_0001.CR2");  // capture()'s path
  EXPECT_EQ(img->camera_files[0].mime_type, "image/x-canon-cr2");
  EXPECT_EQ(img->camera_files[0].bytes, cam_state->spec.raw);
  EXPECT_EQ(img->camera_files[1].name, "IMG_0001.JPG");  // the FileAdded event
  EXPECT_FALSE(img->rgb.empty());
  EXPECT_TRUE(cam_state->card.empty());
  EXPECT_EQ(img->metadata.count("card_delete_error"), 0u);
}

TEST_F(Gphoto2StillCameraTest, TriggerModeCollectsEveryFileFromEvents) {
  auto cam_state = lib_->addCamera(canon());
  Gphoto2StillCameraConfig c = canonConfig();
  c.mode = Gphoto2CaptureMode::Trigger;
  c.initial.raw = true;
  auto cam = make(c);
  ASSERT_TRUE(cam->open().ok());
  auto img = cam->capture();
  ASSERT_TRUE(img.ok()) << img.status();
  EXPECT_EQ(img->camera_files.size(), 2u);
  EXPECT_THAT(cam_state->calls, ::testing::Contains("trigger"));
}

TEST_F(Gphoto2StillCameraTest, AJpeglessShotIsAClearError) {
  auto cam_state = lib_->addCamera(canon());
  Gphoto2StillCameraConfig c = canonConfig();
  c.format_raw = "RAW";
  c.initial.raw = true;
  auto cam = make(c);
  ASSERT_TRUE(cam->open().ok());
  auto img = cam->capture();
  EXPECT_EQ(img.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(img.status()), HasSubstr("the camera wrote no JPEG (IMG_0001.CR2)"));
  EXPECT_THAT(messageOf(img.status()), HasSubstr("dslr.yaml:12: devices.dslr.format_raw"));
}

TEST_F(Gphoto2StillCameraTest, NoCameraSaysSoAndWhatIsOnTheBus) {
  auto cam = make();
  Status st = cam->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(messageOf(st), HasSubstr("dslr (gphoto2): dslr.yaml:5: devices.dslr.camera: no camera found"));
  EXPECT_THAT(messageOf(st), HasSubstr("no USB device of a camera maker is present"));
  EXPECT_EQ(cam->state(), DeviceState::Disconnected);
  usb_->plug({.vendor_id = 0x04a9, .product_id = 0x3218, .bus = 1, .product = "Canon Digital Camera"});
  EXPECT_THAT(messageOf(cam->open()),
              HasSubstr("camera makers' USB devices present: 04a9:3218 Canon Digital Camera"));
  lib_->addCamera(canon());  // switched on
  EXPECT_TRUE(cam->open().ok());
}

TEST_F(Gphoto2StillCameraTest, AnUnknownWidgetNamesTheKeyAndTheCamerasWidgets) {
  FakeCameraSpec nikon = canon();
  nikon.abilities.model = "Nikon DSC D7000";
  nikon.widgets[2].name = "f-number";
  lib_->addCamera(nikon);
  auto cam = make();
  Status st = cam->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(st),
              HasSubstr("dslr.yaml:9: devices.dslr.aperture_widget: the camera has no config widget "
                        "'aperture' (it has: f-number, imageformat, iso, shutterspeed)"));
  Gphoto2StillCameraConfig c = canonConfig();
  c.aperture_widget = "f-number";
  EXPECT_TRUE(make(c)->open().ok());
}

TEST_F(Gphoto2StillCameraTest, AFormatValueTheCameraDoesNotOfferIsRefused) {
  lib_->addCamera(canon());
  Gphoto2StillCameraConfig c = canonConfig();
  c.format_raw = "RAW+JPEG";
  Status st = make(c)->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(messageOf(st),
              HasSubstr("dslr.yaml:12: devices.dslr.format_raw: widget 'imageformat' has no choice "
                        "'RAW+JPEG' (it offers: Large Fine JPEG, RAW + Large Fine JPEG, RAW)"));
}

TEST_F(Gphoto2StillCameraTest, UnsupportedCaptureNamesTheModeToUse) {
  FakeCameraSpec dir = canon();
  dir.abilities = {.model = "Directory Browse", .driver = "directory", .delete_files = true};
  dir.port = "disk:/srv/pictures";
  lib_->addCamera(dir);
  Status st = make()->open();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(messageOf(st),
              HasSubstr("dslr.yaml:7: devices.dslr.capture_mode: Directory Browse (camlib directory) "
                        "cannot capture remotely: set capture_mode to external"));
}

TEST_F(Gphoto2StillCameraTest, ThePentaxKxOpensOnlyWithModelAndPort) {
  // The pentax camlib's K-x is in its model table, not in its abilities list: autodetect does not see it.
  FakeCameraSpec kx;
  kx.abilities = {.model = "Pentax K20D",
                  .driver = "pentax",
                  .capture_image = true,
                  .trigger_capture = true,
                  .config = true,
                  .delete_files = true};
  kx.port = "usbscsi:/dev/sg1";
  kx.autodetected = false;
  kx.folder = "/";
  kx.name_pattern = "capt{:04d}";
  kx.widgets = {fakeRadio("iso", {"100", "200", "400", "800", "1600", "3200"}, "200"),
                fakeText("shutterspeed", "1/60"), fakeText("aperture", "5.6"),
                fakeRadio("imageformat", {"JPEG", "RAW", "RAW+JPEG"}, "JPEG")};
  kx.files_per_format = {{"JPEG", {"jpg"}}, {"RAW+JPEG", {"pef", "jpg"}}};
  kx.jpeg = jpegOf({40, 30}, {0, 255, 0});
  kx.raw = {'M', 'M', 0, '*', 'P', 'E', 'F'};
  auto state = lib_->addCamera(kx);
  Gphoto2StillCameraConfig c;
  c.initial = {.iso = 400, .shutter_s = 2.0, .aperture_f = 11, .raw = true};
  EXPECT_EQ(make(c)->open().code(), absl::StatusCode::kUnavailable);  // autodetect finds nothing
  c.connection = {"Pentax K20D", "usbscsi:/dev/sg1"};
  auto cam = make(c);
  ASSERT_TRUE(cam->open().ok());
  EXPECT_EQ(state->widgets["shutterspeed"].value, "2/1");  // text widgets: the camlib reads "%d/%d"
  EXPECT_EQ(state->widgets["aperture"].value, "11");
  auto img = cam->capture();
  ASSERT_TRUE(img.ok()) << img.status();
  ASSERT_EQ(img->camera_files.size(), 2u);
  EXPECT_EQ(img->camera_files[0].name, "capt0001.pef");
  EXPECT_EQ(img->camera_files[0].mime_type, "image/x-pentax-pef");
  EXPECT_EQ(img->camera_files[0].bytes, kx.raw);
}

TEST_F(Gphoto2StillCameraTest, AVanishedCameraDisconnectsAndReopenRecovers) {
  auto cam_state = lib_->addCamera(canon());
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  cam_state->vanished = true;
  auto img = cam->capture();
  EXPECT_EQ(img.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(messageOf(img.status()), HasSubstr("dslr (gphoto2): capture: I/O problem"));
  EXPECT_EQ(cam->state(), DeviceState::Disconnected);
  EXPECT_EQ(cam_state->open_sessions, 0);  // the dead session was closed
  EXPECT_EQ(cam->capture().status().code(), absl::StatusCode::kUnavailable);
  cam_state->vanished = false;
  ASSERT_TRUE(cam->open().ok());
  EXPECT_TRUE(cam->capture().ok());
}

TEST_F(Gphoto2StillCameraTest, BusyAndCorruptTransfersAreReportedNotHidden) {
  auto cam_state = lib_->addCamera(canon());
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  cam_state->corrupt_download = true;
  EXPECT_EQ(cam->capture().status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(cam->state(), DeviceState::Ready);
  cam_state->spec.jpeg = {0xff, 0xd8, 0x00, 0x01};  // truncated JPEG
  auto img = cam->capture();
  EXPECT_EQ(img.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(messageOf(img.status()), HasSubstr("IMG_0002.JPG (4 bytes) is not a readable JPEG"));
}

TEST_F(Gphoto2StillCameraTest, CancelBeforeTheShutterIsAborted) {
  lib_->addCamera(canon());
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  std::stop_source stop;
  stop.request_stop();
  EXPECT_EQ(cam->capture(stop.get_token()).status().code(), absl::StatusCode::kAborted);
}

TEST_F(Gphoto2StillCameraTest, PropertiesAnswerWhileACaptureHoldsTheCamera) {
  auto cam_state = lib_->addCamera(canon());
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  std::promise<void> entered, release;
  std::shared_future<void> released = release.get_future().share();
  cam_state->during_capture = [&] {
    entered.set_value();
    released.wait();
  };
  std::thread shooter([&] { EXPECT_TRUE(cam->capture().ok()); });
  entered.get_future().wait();
  EXPECT_EQ(cam->state(), DeviceState::Busy);
  EXPECT_EQ(std::get<int64_t>(*cam->properties().get("iso")), 400);  // from the cache, not the camera
  EXPECT_EQ(std::get<std::string>(*cam->properties().get("port")), "usb:001,007");
  EXPECT_EQ(cam->imageSize(), cv::Size(4288, 2848));
  release.set_value();
  shooter.join();
  EXPECT_EQ(cam->imageSize(), cv::Size(64, 48));
}

TEST_F(Gphoto2StillCameraTest, LiveViewDecodesAndScalesThePreview) {
  lib_->addCamera(canon());
  auto cam = make();
  ASSERT_TRUE(cam->open().ok());
  auto frame = cam->liveViewFrame(16);
  ASSERT_TRUE(frame.ok()) << frame.status();
  EXPECT_EQ(frame->size(), cv::Size(16, 12));
}

TEST_F(Gphoto2StillCameraTest, ExternalModeWaitsForANewFileAndTimesOut) {
  FakeCameraSpec dir = canon();
  dir.abilities = {.model = "Directory Browse", .driver = "directory", .delete_files = true};
  dir.port = "disk:/srv/pictures";
  dir.folder = "/";
  auto state = lib_->addCamera(dir);
  state->card["/old.jpg"] = dir.jpeg;
  Gphoto2StillCameraConfig c = canonConfig();
  c.mode = Gphoto2CaptureMode::External;
  c.iso_widget = c.shutter_widget = c.aperture_widget = c.format_widget = "";
  c.capture_timeout_ms = 1000;
  auto cam = make(c);
  ASSERT_TRUE(cam->open().ok());
  auto img = cam->capture();
  EXPECT_EQ(img.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_THAT(messageOf(img.status()), HasSubstr("no new file in / within 1.0 s"));
  state->card["/new.jpg"] = dir.jpeg;
  img = cam->capture();
  ASSERT_TRUE(img.ok()) << img.status();
  ASSERT_EQ(img->camera_files.size(), 1u);
  EXPECT_EQ(img->camera_files[0].name, "new.jpg");
}

TEST(Gphoto2Files, MimeTypesByExtension) {
  EXPECT_EQ(mimeTypeForFile("capt0001.PEF"), "image/x-pentax-pef");
  EXPECT_EQ(mimeTypeForFile("DSC_0001.NEF"), "image/x-nikon-nef");
  EXPECT_EQ(mimeTypeForFile("x.dng"), "image/x-adobe-dng");
  EXPECT_EQ(mimeTypeForFile("notes.txt"), "application/octet-stream");
  EXPECT_TRUE(isJpegFile("IMG_1.JPG"));
  EXPECT_FALSE(isJpegFile("IMG_1.CR2"));
}

TEST(Gphoto2Connection, ResolvesFromAutodetect) {
  const std::vector<GpDetected> two = {{"Canon EOS 600D", "usb:001,007"}, {"Nikon DSC D7000", "usb:001,009"}};
  EXPECT_EQ(resolveConnection({"", ""}, two).status().code(), absl::StatusCode::kFailedPrecondition);
  auto nikon = resolveConnection({"Nikon DSC D7000", ""}, two);
  ASSERT_TRUE(nikon.ok());
  EXPECT_EQ(nikon->port, "usb:001,009");
  auto by_port = resolveConnection({"", "usb:001,007"}, two);
  ASSERT_TRUE(by_port.ok());
  EXPECT_EQ(by_port->model, "Canon EOS 600D");
  auto explicit_both = resolveConnection({"Pentax K20D", "usbscsi:/dev/sg1"}, {});
  ASSERT_TRUE(explicit_both.ok());
  EXPECT_THAT(messageOf(resolveConnection({"", ""}, {}).status()), HasSubstr("it found none"));
}

}  // namespace
}  // namespace mvhsi::drivers
