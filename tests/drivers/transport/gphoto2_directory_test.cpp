// SPDX-License-Identifier: Apache-2.0
// The real libgphoto2 wrapper against libgphoto2's "Directory Browse" camera (camlibs/directory, port
// "disk:<folder>"): listing, download byte for byte, delete, the errors for capture (unsupported), an unknown
// model, a missing folder and no camera; and the still camera's download path on it (capture_mode external).
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/base/clock.h"
#include "drivers/still_camera/gphoto2_still_camera.h"
#include "drivers/transport/gphoto2_camera_lib.h"

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

namespace mvhsi::drivers {
namespace {

// libgphoto2-port's usb1 iolib (libusb1/libusb1.c) does not free an empty device list: on a machine without
// any USB device (this one; a machine with a USB bus has its hubs) loading the port list leaks 8 bytes and
// each autodetect ~45 kB (it lists again for every camera model), inside the library. The tests of this
// file ignore leaks while they run; the wrapper's own handles are RAII and its logic runs leak-checked on
// the fake.
#if defined(__SANITIZE_ADDRESS__)
struct IgnoreLibgphoto2Leaks {
  IgnoreLibgphoto2Leaks() { __lsan_disable(); }
  ~IgnoreLibgphoto2Leaks() { __lsan_enable(); }
};
#else
struct IgnoreLibgphoto2Leaks {};
#endif

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

class Gphoto2DirectoryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           fmt::format("mvhsi-gphoto2-{}-{}", ::getpid(),
                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cv::imencode(".jpg", cv::Mat(30, 40, CV_8UC3, cv::Scalar(200, 100, 50)), jpeg_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Written whole, then renamed in: the camera (here the test) never shows a half-written file.
  void write(const std::string& name, const std::vector<uint8_t>& bytes) {
    const fs::path tmp = dir_ / (".part-" + name);
    std::ofstream(tmp, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    fs::rename(tmp, dir_ / name);
  }
  GpConnection connection() const { return {"Directory Browse", "disk:" + dir_.string()}; }

  IgnoreLibgphoto2Leaks ignore_leaks_{};
  fs::path dir_;
  std::vector<uint8_t> jpeg_;
  LibGphoto2 lib_;
};

TEST_F(Gphoto2DirectoryTest, ListsDownloadsAndDeletesFiles) {
  write("IMG_0001.JPG", jpeg_);
  const std::vector<uint8_t> raw = {'M', 'M', 0, '*', 1, 2, 3, 4, 5};
  write("IMG_0001.PEF", raw);
  auto cam = lib_.open(connection());
  ASSERT_TRUE(cam.ok()) << cam.status();
  EXPECT_EQ((*cam)->abilities().model, "Directory Browse");
  EXPECT_FALSE((*cam)->abilities().capture_image);
  EXPECT_TRUE((*cam)->abilities().delete_files);
  auto files = (*cam)->listFiles("/");
  ASSERT_TRUE(files.ok()) << files.status();
  std::sort(files->begin(), files->end());
  EXPECT_THAT(*files, ElementsAre("IMG_0001.JPG", "IMG_0001.PEF"));
  auto bytes = (*cam)->download({"/", "IMG_0001.PEF"});
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(*bytes, raw);
  ASSERT_TRUE((*cam)->deleteFile({"/", "IMG_0001.PEF"}).ok());
  EXPECT_FALSE(fs::exists(dir_ / "IMG_0001.PEF"));
  EXPECT_EQ((*cam)->download({"/", "nope.jpg"}).status().code(), absl::StatusCode::kNotFound);
}

TEST_F(Gphoto2DirectoryTest, CaptureAndConfigAreUnsupported) {
  auto cam = lib_.open(connection());
  ASSERT_TRUE(cam.ok()) << cam.status();
  Status st = (*cam)->capture().status();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnimplemented);
  EXPECT_THAT(messageOf(st), HasSubstr("capture: Unsupported operation"));
  EXPECT_EQ((*cam)->widget("iso").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(Gphoto2DirectoryTest, UnknownModelAndMissingFolderAreNotFound) {
  Status st = lib_.open({"Pentax K-x", "usbscsi:/dev/sg1"}).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), HasSubstr("libgphoto2 knows no camera model 'Pentax K-x'"));
  EXPECT_THAT(messageOf(st), HasSubstr("Pentax K20D"));  // the pentax camlib's models are offered
  st = lib_.open({"Directory Browse", "disk:" + (dir_ / "absent").string()}).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(messageOf(st), HasSubstr("no such folder"));
}

TEST_F(Gphoto2DirectoryTest, NoCameraOnThisMachine) {
  auto found = lib_.autodetect();
  ASSERT_TRUE(found.ok()) << found.status();
  if (!found->empty()) GTEST_SKIP() << "a camera is connected";
  Status st = lib_.open({}).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(messageOf(st), HasSubstr("no camera found by autodetect"));
}

TEST_F(Gphoto2DirectoryTest, StillCameraDownloadsANewFileAndDeletesIt) {
  write("old.jpg", jpeg_);
  Gphoto2StillCameraConfig c;
  c.connection = connection();
  c.mode = Gphoto2CaptureMode::External;
  c.iso_widget = c.shutter_widget = c.aperture_widget = c.format_widget = "";
  c.delete_from_card = true;
  VirtualClock clock;
  Gphoto2StillCamera cam(c, std::make_shared<LibGphoto2>(), nullptr, clock);
  ASSERT_TRUE(cam.open().ok()) << cam.open();
  write("IMG_0042.JPG", jpeg_);  // the shutter released by hand
  auto img = cam.capture();
  ASSERT_TRUE(img.ok()) << img.status();
  ASSERT_EQ(img->camera_files.size(), 1u);
  EXPECT_EQ(img->camera_files[0].name, "IMG_0042.JPG");
  EXPECT_EQ(img->camera_files[0].bytes, jpeg_);
  EXPECT_EQ(img->rgb.size(), cv::Size(40, 30));
  EXPECT_NEAR(img->rgb.at<cv::Vec3b>(15, 20)[0], 200, 4);
  EXPECT_FALSE(fs::exists(dir_ / "IMG_0042.JPG"));
  EXPECT_TRUE(fs::exists(dir_ / "old.jpg"));  // files from before open() are left alone
  EXPECT_EQ(img->metadata.at("port"), "disk:" + dir_.string());
}

}  // namespace
}  // namespace mvhsi::drivers
