// SPDX-License-Identifier: Apache-2.0
#include "core/calib/calibration_file.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/base/atomic_file.h"
#include "tests/core/calib/test_paths.h"

namespace mvhsi::calib {
namespace {

namespace fs = std::filesystem;

class CalibrationFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("mvhsi_calfile_{}", ::getpid());
    fs::create_directories(dir_);
    cal_.board = {9, 6, 25};
    cal_.camera.image_size = {4288, 2848};
    cal_.camera.K = cv::Matx33d(3272.71234567891, 0, 2150.3, 0, 3272.9, 1418.6, 0, 0, 1);
    cal_.camera.dist = {-0.11, 0.09, 0.0011, -0.0017, -0.02};
    cal_.rms_px = 0.12;
    ViewReport v;
    v.name = "a.png";
    v.used = true;
    v.rms_px = 0.1;
    cal_.views.push_back(v);
    ViewReport r;
    r.name = "b.png";
    r.reason = "no 9x6 chessboard found";
    cal_.views.push_back(r);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  MonoCalibration cal_;
  VirtualClock clock_;
};

TEST_F(CalibrationFileTest, RoundTripKeepsTheModelAndIdentity) {
  auto id = newCalibrationIdentity(clock_, "camera");
  EXPECT_EQ(id.id.rfind("cal-", 0), 0u);
  ASSERT_TRUE(writeCameraCalibration(dir_ / "c.yml", cal_, &id).ok());
  EXPECT_EQ(id.content_sha256.size(), 64u);
  auto r = readCameraCalibration(dir_ / "c.yml");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->identity.verified);
  EXPECT_EQ(r->identity.id, id.id);
  EXPECT_EQ(r->identity.content_sha256, id.content_sha256);
  EXPECT_EQ(r->camera.K, cal_.camera.K);  // bit-exact: FileStorage writes 17 significant digits
  EXPECT_EQ(r->camera.dist, cal_.camera.dist);
  EXPECT_EQ(r->camera.image_size, cal_.camera.image_size);
  // Two runs never share an id.
  EXPECT_NE(newCalibrationIdentity(clock_, "camera").id, id.id);
}

TEST_F(CalibrationFileTest, EditedOrTruncatedFilesAreRefused) {
  auto id = newCalibrationIdentity(clock_, "camera");
  ASSERT_TRUE(writeCameraCalibration(dir_ / "c.yml", cal_, &id).ok());
  auto text = readFile(dir_ / "c.yml");
  ASSERT_TRUE(text.ok());
  std::string edited = *text;
  const size_t pos = edited.find("3.2727123");
  ASSERT_NE(pos, std::string::npos);
  edited[pos + 2] = '9';  // someone "fixed" fx by hand
  ASSERT_TRUE(writeFileAtomic(dir_ / "edited.yml", edited).ok());
  auto e = readCameraCalibration(dir_ / "edited.yml");
  EXPECT_EQ(e.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(messageOf(e.status()).find("edited.yml"), std::string::npos);
  ASSERT_TRUE(writeFileAtomic(dir_ / "cut.yml", text->substr(0, text->size() / 2)).ok());
  EXPECT_EQ(readCameraCalibration(dir_ / "cut.yml").status().code(), absl::StatusCode::kDataLoss);
  ASSERT_TRUE(writeFileAtomic(dir_ / "junk.yml", "\x01\x02 not yaml {{{").ok());
  EXPECT_FALSE(readCameraCalibration(dir_ / "junk.yml").ok());
  EXPECT_EQ(readCameraCalibration(dir_ / "none.yml").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(CalibrationFileTest, WrongKindIsRefused) {
  auto id = newCalibrationIdentity(clock_, "rig");
  ASSERT_TRUE(writeCalibrationFile(dir_ / "rig.yml", &id, [](cv::FileStorage& fs) { fs << "x" << 1; }).ok());
  auto r = readCameraCalibration(dir_ / "rig.yml");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(r.status()).find("'rig'"), std::string::npos);
}

TEST_F(CalibrationFileTest, ReadsOpenCvsOwnCalibrationOutput) {
  const fs::path sample = mvhsi::testing::opencvSampleDir() / "left_intrinsics.yml";
  if (!fs::exists(sample)) GTEST_SKIP() << "opencv-doc not installed";
  auto r = readCameraCalibration(sample);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(r->identity.verified);
  EXPECT_NEAR(r->camera.fx(), 535.9157, 1e-3);
  EXPECT_EQ(r->camera.image_size, cv::Size(640, 480));
}

// Found by fuzzing (tests/fuzz/corpus/calibration/regress-rig-huge-image.yaml): an image size from the file
// was allocated and ray-traced as it stood.
TEST_F(CalibrationFileTest, ImageSizeBeyondAnyCameraIsRefused) {
  const std::string text =
      "%YAML:1.0\n---\nimage_width: 2000000000\nimage_height: 48\n"
      "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 80., 0., 32., 0., 80., "
      "24., "
      "0., 0., 1. ]\n"
      "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., "
      "0., 0. "
      "]\n";
  ASSERT_TRUE(writeFileAtomic(dir_ / "big.yml", text).ok());
  auto r = readCameraCalibration(dir_ / "big.yml");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
  EXPECT_NE(messageOf(r.status()).find("image size 2000000000×48 is beyond 16384 pixels a side"),
            std::string::npos)
      << r.status();
}

// Found by fuzzing (tests/fuzz/corpus/calibration/regress-xml-*): OpenCV 4.6's XML parser crashed the
// process on these (a null dereference, not an exception); NUL bytes crashed it too.
TEST_F(CalibrationFileTest, XmlAndBinaryFilesAreRefusedBeforeOpenCvParsesThem) {
  ASSERT_TRUE(writeFileAtomic(dir_ / "cut.xml", "<?xml vern=").ok());
  auto xml = readCameraCalibration(dir_ / "cut.xml");
  EXPECT_EQ(xml.status().code(), absl::StatusCode::kInvalidArgument) << xml.status();
  EXPECT_NE(messageOf(xml.status()).find("an XML calibration file; mvhsi reads the YAML form"),
            std::string::npos)
      << xml.status();
  ASSERT_TRUE(writeFileAtomic(dir_ / "nul.yml", std::string("%YAML:1.0\n---\na: 1\0\n", 20)).ok());
  auto nul = readCameraCalibration(dir_ / "nul.yml");
  EXPECT_EQ(nul.status().code(), absl::StatusCode::kDataLoss) << nul.status();
  EXPECT_NE(messageOf(nul.status()).find("byte 18 is NUL"), std::string::npos) << nul.status();
}

// Found by fuzzing (tests/fuzz/corpus/calibration/regress-indent-*): OpenCV 4.6's YAML parser never returns
// when a line is indented less than the first key, and yaml-cpp accepts such a text.
TEST_F(CalibrationFileTest, AnIndentedFirstKeyIsRefusedBeforeOpenCvLoopsOnIt) {
  ASSERT_TRUE(writeFileAtomic(dir_ / "indented.yml", "%YAML:1.0\n a: []\ns: -\n").ok());
  auto r = readCameraCalibration(dir_ / "indented.yml");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss) << r.status();
  EXPECT_NE(messageOf(r.status()).find("indented.yml:2: the first key is indented"), std::string::npos)
      << r.status();
  // OpenCV's own layout (directive, document marker, keys in column 1, nested lines indented) still reads.
  CalibrationIdentity id = newCalibrationIdentity(clock_, "camera");
  ASSERT_TRUE(writeCameraCalibration(dir_ / "ok.yml", cal_, &id).ok());
  EXPECT_TRUE(readCameraCalibration(dir_ / "ok.yml").ok());
}

TEST_F(CalibrationFileTest, RosCameraInfoHasTheRosLayout) {
  ASSERT_TRUE(writeRosCameraInfo(dir_ / "c.yaml", "centre", cal_.camera).ok());
  auto text = readFile(dir_ / "c.yaml");
  ASSERT_TRUE(text.ok());
  for (const char* key : {"image_width: 4288", "camera_name: centre", "distortion_model: plumb_bob",
                          "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [3272.71234567891, 0, 2150.3",
                          "rectification_matrix:", "projection_matrix:\n  rows: 3\n  cols: 4"})
    EXPECT_NE(text->find(key), std::string::npos) << key;
}

}  // namespace
}  // namespace mvhsi::calib
