// SPDX-License-Identifier: Apache-2.0
// `mvhsi calibrate …` end to end: the binary, its JSON summary, its files and its errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/base/atomic_file.h"
#include "core/calib/calibration_file.h"
#include "tests/core/calib/test_paths.h"

namespace mvhsi {
namespace {

namespace fs = std::filesystem;

using mvhsi::testing::CliRun;
using ::testing::HasSubstr;

CliRun run(const std::string& args, const fs::path& dir) { return mvhsi::testing::runMvhsi(args, dir); }

class CalibrateCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("mvhsi_calcli_{}", ::getpid());
    fs::create_directories(dir_);
    ASSERT_TRUE(fs::exists(mvhsi::testing::mvhsiBinary()))
        << mvhsi::testing::mvhsiBinary() << " missing: the build makes it with the tests";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(CalibrateCliTest, MonoOnAnOrdinaryPhotoSetPrintsASummaryAndWritesFiles) {
  const auto files = mvhsi::testing::opencvChessboards();
  if (files.empty()) GTEST_SKIP() << "OpenCV sample chessboards not installed (Debian package opencv-doc)";
  std::string args = "calibrate mono --board 9x6 --square 25 --out " + (dir_ / "camera.yml").string();
  for (const auto& f : files) args += " " + f.string();
  const CliRun r = run(args, dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_LT(j["rms_px"].get<double>(), 0.3);
  EXPECT_EQ(j["used"].size(), files.size());
  EXPECT_EQ(j["rejected"].size(), 0u);
  EXPECT_EQ(j["K"].size(), 3u);
  EXPECT_EQ(j["distortion"].size(), 5u);
  EXPECT_EQ(j["views"].size(), files.size());
  auto cal = calib::readCameraCalibration(dir_ / "camera.yml");
  ASSERT_TRUE(cal.ok()) << cal.status();
  EXPECT_EQ(cal->identity.id, j["calibration"]["id"].get<std::string>());
  EXPECT_EQ(cal->identity.content_sha256, j["calibration"]["sha256"].get<std::string>());
  EXPECT_TRUE(fs::exists(j["camera_info"].get<std::string>()));
  EXPECT_EQ(fs::path(j["camera_info"].get<std::string>()).filename(), "camera_camera_info.yaml");
}

TEST_F(CalibrateCliTest, StereoPairsOfAnOrdinaryTwoCameraSet) {
  const auto l = mvhsi::testing::opencvChessboards("left");
  const auto r = mvhsi::testing::opencvChessboards("right");
  if (l.empty() || l.size() != r.size()) GTEST_SKIP() << "OpenCV sample chessboards not installed";
  std::string args = "calibrate stereo --board 9x6 --square 25 --out " + (dir_ / "pair.yml").string();
  for (size_t i = 0; i < l.size(); ++i) args += " --pair " + l[i].string() + " " + r[i].string();
  const CliRun run_ = run(args, dir_);
  ASSERT_EQ(run_.exit_code, 0) << run_.err;
  const auto j = nlohmann::json::parse(run_.out);
  EXPECT_LT(j["rms_px"].get<double>(), 0.4);
  EXPECT_LT(j["epipolar_rms_px"].get<double>(), 0.4);
  EXPECT_EQ(j["used"].size(), l.size());
  EXPECT_TRUE(fs::exists(dir_ / "pair.yml"));
  EXPECT_TRUE(fs::exists(j["camera_info"][1].get<std::string>()));
  const CliRun odd =
      run("calibrate stereo --board 9x6 --square 25 --out x.yml --pair " + l[0].string(), dir_);
  EXPECT_NE(odd.exit_code, 0);
  // Rig-only options are refused for a pair set rather than silently ignored (and the converse).
  const CliRun rig_only =
      run("calibrate stereo --board 9x6 --square 25 --out x.yml --min-shots 5 --z-range 100:200 "
          "--pair " +
              l[0].string() + " " + r[0].string(),
          dir_);
  EXPECT_NE(rig_only.exit_code, 0);
  EXPECT_THAT(rig_only.err, HasSubstr("--z-range"));
  EXPECT_THAT(rig_only.err, HasSubstr("5-view rig shots only"));
  const CliRun pair_only = run("calibrate stereo --board 9x6 --square 25 --out x.yml --camera-right " +
                                   (dir_ / "pair.yml").string() + " " + l[0].string(),
                               dir_);
  EXPECT_NE(pair_only.exit_code, 0);
  EXPECT_THAT(pair_only.err, HasSubstr("--pair sets only"));
}

TEST_F(CalibrateCliTest, ImagesWithoutABoardAreListedNotFatal) {
  const auto files = mvhsi::testing::opencvChessboards();
  if (files.size() < 4) GTEST_SKIP() << "OpenCV sample chessboards not installed (Debian package opencv-doc)";
  const fs::path blank = dir_ / "blank.png";
  ASSERT_TRUE(cv::imwrite(blank.string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90))));
  std::string args =
      "calibrate mono --board 9x6 --square 25 --out " + (dir_ / "c.yml").string() + " " + blank.string();
  for (size_t k = 0; k < 4; ++k) args += " " + files[k].string();
  const CliRun r = run(args, dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["rejected"].size(), 1u);
  EXPECT_EQ(fs::path(j["rejected"][0].get<std::string>()).filename(), "blank.png");
  EXPECT_EQ(j["views"][0]["reason"], "no 9x6 chessboard found");
}

TEST_F(CalibrateCliTest, FailuresExitNonZeroWithAMessage) {
  const fs::path blank = dir_ / "blank.png";
  ASSERT_TRUE(cv::imwrite(blank.string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90))));
  const CliRun none = run("calibrate mono --board 9x6 --square 25 --out " + (dir_ / "c.yml").string() + " " +
                              blank.string() + " " + blank.string() + " " + blank.string(),
                          dir_);
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_NE(none.err.find("no 9x6 chessboard found"), std::string::npos) << none.err;
  EXPECT_FALSE(fs::exists(dir_ / "c.yml"));
  const CliRun bad_board =
      run("calibrate mono --board 9by6 --square 25 --out " + (dir_ / "c.yml").string() + " " + blank.string(),
          dir_);
  EXPECT_EQ(bad_board.exit_code, 1);
  EXPECT_NE(bad_board.err.find("COLSxROWS"), std::string::npos) << bad_board.err;
  const fs::path junk = dir_ / "junk.png";
  ASSERT_TRUE(writeFileAtomic(junk, "not an image").ok());
  const CliRun unreadable =
      run("calibrate mono --board 9x6 --square 25 --out " + (dir_ / "c.yml").string() + " " + junk.string(),
          dir_);
  EXPECT_EQ(unreadable.exit_code, 1);
  EXPECT_NE(unreadable.err.find("junk.png"), std::string::npos) << unreadable.err;
}

}  // namespace
}  // namespace mvhsi
