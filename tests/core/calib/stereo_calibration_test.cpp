// SPDX-License-Identifier: Apache-2.0
#include "core/calib/stereo_calibration.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/base/atomic_file.h"
#include "core/base/sha256.h"
#include "tests/core/calib/test_paths.h"

namespace mvhsi::calib {
namespace {

namespace fs = std::filesystem;

std::vector<StereoPairImages> samplePairs() {
  std::vector<StereoPairImages> pairs;
  const auto l = mvhsi::testing::opencvChessboards("left");
  const auto r = mvhsi::testing::opencvChessboards("right");
  for (size_t i = 0; i < std::min(l.size(), r.size()); ++i)
    pairs.push_back({{l[i].filename().string(), cv::imread(l[i].string())},
                     {r[i].filename().string(), cv::imread(r[i].string())}});
  return pairs;
}

TEST(StereoCalibrationTest, OrdinaryCameraPairCalibratesAndRectifies) {
  const auto pairs = samplePairs();
  if (pairs.empty()) GTEST_SKIP() << "OpenCV sample chessboards not installed (Debian package opencv-doc)";
  const BoardSpec board{9, 6, 25.0};
  auto cal = calibrateStereoPairs(pairs, board);
  ASSERT_TRUE(cal.ok()) << cal.status();
  // Sub-pixel corners on 640×480 JPEGs: a fraction of a pixel both ways.
  EXPECT_LT(cal->rms_px, 0.4);
  EXPECT_LT(cal->epipolar_rms_px, 0.4);
  // A side-by-side rig: the baseline is along x (OpenCV documents this set as ~3.3 squares apart).
  EXPECT_GT(std::abs(cal->pose.T[0]) / cal->baseline_mm, 0.99);
  EXPECT_NEAR(cal->baseline_mm / board.square_mm, 3.33, 0.1);
  // After rectification the same corner lies on the same row in both images.
  auto dl = detectChessboard(pairs[0].left.image, board);
  auto dr = detectChessboard(pairs[0].right.image, board);
  ASSERT_TRUE(dl && dr);
  std::vector<cv::Point2f> rl, rr;
  cv::undistortPoints(dl->corners, rl, cal->left.Kmat(), cal->left.distMat(), cv::Mat(cal->R1),
                      cv::Mat(cal->P1));
  cv::undistortPoints(dr->corners, rr, cal->right.Kmat(), cal->right.distMat(), cv::Mat(cal->R2),
                      cv::Mat(cal->P2));
  for (size_t k = 0; k < rl.size(); ++k) EXPECT_NEAR(rl[k].y, rr[k].y, 0.6) << k;
}

TEST(StereoCalibrationTest, FileRoundTrip) {
  const auto pairs = samplePairs();
  if (pairs.empty()) GTEST_SKIP() << "OpenCV sample chessboards not installed (Debian package opencv-doc)";
  auto cal = calibrateStereoPairs(pairs, BoardSpec{9, 6, 25.0});
  ASSERT_TRUE(cal.ok());
  const fs::path dir = fs::temp_directory_path() / fmt::format("mvhsi_stereofile_{}", ::getpid());
  fs::create_directories(dir);
  ASSERT_TRUE(writeStereoCalibration(dir / "pair.yml", &*cal).ok());
  auto back = readStereoCalibration(dir / "pair.yml");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->pose.R, cal->pose.R);
  EXPECT_EQ(back->pose.T, cal->pose.T);
  EXPECT_EQ(back->P2, cal->P2);
  EXPECT_EQ(back->left.K, cal->left.K);
  fs::remove_all(dir);
}

// Found by fuzzing (tests/fuzz/corpus/calibration/regress-stereo-t-mm-uchar.yaml): a T_mm stored with another
// element type than double was read as doubles, past the end of its buffer.
TEST(StereoCalibrationTest, TranslationOfAnyElementTypeIsConverted) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("mvhsi_stereo_t_{}", ::getpid());
  fs::create_directories(dir);
  const std::string camera =
      "   image_width: 64\n   image_height: 48\n   camera_matrix: !!opencv-matrix\n      rows: 3\n      "
      "cols: 3\n"
      "      dt: d\n      data: [ 80., 0., 32., 0., 80., 24., 0., 0., 1. ]\n"
      "   distortion_coefficients: !!opencv-matrix\n      rows: 1\n      cols: 4\n      dt: d\n"
      "      data: [ 0., 0., 0., 0. ]\n";
  std::string text =
      "%YAML:1.0\n---\nschema: \"mvhsi.calibration/1\"\nkind: stereo_pair\nleft:\n" + camera + "right:\n" +
      camera +
      "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., "
      "0., 1. ]\n"
      "T_mm: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: u\n   data: [ 60, 2, 1 ]\n";
  text += "content_sha256: \"" + sha256Hex(text) + "\"\n";
  ASSERT_TRUE(writeFileAtomic(dir / "pair.yml", text).ok());
  auto cal = readStereoCalibration(dir / "pair.yml");
  fs::remove_all(dir);
  ASSERT_TRUE(cal.ok()) << cal.status();
  EXPECT_EQ(cal->pose.T, cv::Vec3d(60, 2, 1));
}

TEST(StereoCalibrationTest, PairsWithoutBoardsAreReported) {
  std::vector<StereoPairImages> pairs = {{{"l.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(7))},
                                          {"r.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(7))}}};
  auto cal = calibrateStereoPairs(pairs, BoardSpec{9, 6, 25.0});
  EXPECT_EQ(cal.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(messageOf(cal.status()).find("l.png+r.png"), std::string::npos) << cal.status();
  pairs.push_back({{"l2.png", cv::Mat(480, 640, CV_8UC1)}, {"r2.png", cv::Mat(240, 320, CV_8UC1)}});
  EXPECT_EQ(calibrateStereoPairs(pairs, BoardSpec{9, 6, 25.0}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mvhsi::calib
