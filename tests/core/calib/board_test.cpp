// SPDX-License-Identifier: Apache-2.0
#include "core/calib/board.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/core/calib/test_paths.h"

namespace mvhsi::calib {
namespace {

TEST(BoardSpecTest, ParsesInnerCornerCounts) {
  auto b = parseBoardSpec("9x6", 25.0);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->cols, 9);
  EXPECT_EQ(b->rows, 6);
  EXPECT_TRUE(b->hasUniqueOrientation());
  EXPECT_EQ(b->objectPoint(10), cv::Point3f(25.f, 25.f, 0.f));
  EXPECT_FALSE(parseBoardSpec("9", 25).ok());
  EXPECT_FALSE(parseBoardSpec("9x", 25).ok());
  EXPECT_FALSE(parseBoardSpec("1x6", 25).ok());
  EXPECT_FALSE(parseBoardSpec("9x6", 0).ok());
  EXPECT_FALSE(parseBoardSpec("axb", 5).ok());
}

class SampleBoardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto files = mvhsi::testing::opencvChessboards();
    if (files.empty()) GTEST_SKIP() << "OpenCV sample chessboards not installed (Debian package opencv-doc)";
    image_ = cv::imread(files[0].string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(image_.empty());
  }
  cv::Mat image_;
  BoardSpec board_{9, 6, 25.0};
};

TEST_F(SampleBoardTest, LabellingFollowsTheBoardWhenTheImageIsRotated) {
  // Same physical corner → same id, whatever the detector's scan order (9×6 has a unique orientation).
  auto d0 = detectChessboard(image_, board_);
  ASSERT_TRUE(d0.has_value());
  ASSERT_TRUE(d0->complete);
  EXPECT_TRUE(d0->orientation_unique);
  for (auto rot : {cv::ROTATE_180, cv::ROTATE_90_CLOCKWISE, cv::ROTATE_90_COUNTERCLOCKWISE}) {
    cv::Mat r;
    cv::rotate(image_, r, rot);
    auto d = detectChessboard(r, board_);
    ASSERT_TRUE(d.has_value());
    for (size_t k = 0; k < d->corners.size(); ++k) {
      const cv::Point2f p = d0->corners[k];
      cv::Point2f expect;
      if (rot == cv::ROTATE_180) expect = {image_.cols - 1 - p.x, image_.rows - 1 - p.y};
      if (rot == cv::ROTATE_90_CLOCKWISE) expect = {image_.rows - 1 - p.y, p.x};
      if (rot == cv::ROTATE_90_COUNTERCLOCKWISE) expect = {p.y, image_.cols - 1 - p.x};
      // Sub-pixel refinement of the same corner in a rotated image agrees to a few hundredths of a pixel.
      EXPECT_LT(cv::norm(d->corners[k] - expect), 0.1) << "corner " << k << " rotation " << rot;
    }
  }
}

TEST_F(SampleBoardTest, PartialBoardIsLabelledFromAPrediction) {
  auto full = detectChessboard(image_, board_);
  ASSERT_TRUE(full.has_value());
  // Cut the image through the board, as the sensor edge cuts the top/bottom mirror views.
  float max_x = 0;
  for (const auto& c : full->corners) max_x = std::max(max_x, c.x);
  float min_x = 1e9;
  for (const auto& c : full->corners) min_x = std::min(min_x, c.x);
  const int cut = static_cast<int>(0.5f * (min_x + max_x));
  const cv::Mat part = image_(cv::Rect(0, 0, cut, image_.rows)).clone();
  auto grid = detectPartialChessboard(part, board_);
  ASSERT_TRUE(grid.has_value());
  EXPECT_LT(grid->corners.size(), full->corners.size());
  // A prediction off by ~1/3 of a square (as from a rough mirror pose) still picks the right placement.
  std::vector<cv::Point2f> predicted = full->corners;
  for (auto& p : predicted) p += cv::Point2f(0.3f * static_cast<float>(full->corner_spacing_px), 2.f);
  auto labelled = labelPartialGrid(*grid, board_, predicted, 0.5 * full->corner_spacing_px);
  ASSERT_TRUE(labelled.has_value());
  EXPECT_FALSE(labelled->complete);
  for (size_t k = 0; k < labelled->ids.size(); ++k)
    EXPECT_LT(cv::norm(labelled->corners[k] - full->corners[static_cast<size_t>(labelled->ids[k])]), 0.1);
  // A prediction a whole square off is rejected rather than mislabelled.
  for (auto& p : predicted) p += cv::Point2f(0.7f * static_cast<float>(full->corner_spacing_px), 0);
  auto shifted = labelPartialGrid(*grid, board_, predicted, 0.3 * full->corner_spacing_px);
  if (shifted) {
    for (size_t k = 0; k < shifted->ids.size(); ++k)
      EXPECT_GT(cv::norm(shifted->corners[k] - full->corners[static_cast<size_t>(shifted->ids[k])]), 1.0);
  }
}

TEST_F(SampleBoardTest, PredictedCornersRefineOntoRealCorners) {
  auto full = detectChessboard(image_, board_);
  ASSERT_TRUE(full.has_value());
  std::vector<cv::Point2f> predicted = full->corners;
  for (auto& p : predicted) p += cv::Point2f(1.5f, -1.0f);
  auto r = refinePredictedCorners(image_, board_, predicted, full->ids, full->corner_spacing_px, 4.0);
  EXPECT_GT(r.ids.size(), full->ids.size() * 9 / 10);
  for (size_t k = 0; k < r.ids.size(); ++k)
    EXPECT_LT(cv::norm(r.corners[k] - full->corners[static_cast<size_t>(r.ids[k])]), 0.15);
  // Predictions in the middle of squares are not corners: the saddle test refuses them.
  std::vector<cv::Point2f> off = full->corners;
  for (size_t k = 0; k + board_.cols + 1 < off.size(); ++k)
    off[k] = (full->corners[k] + full->corners[k + 1] + full->corners[k + board_.cols] +
              full->corners[k + board_.cols + 1]) * 0.25f;
  std::vector<int> ids;
  // (only where the shifted neighbours, which set the saddle test's axes, are shifted too)
  for (int j = 0; j + 2 < board_.rows; ++j)
    for (int i = 0; i + 2 < board_.cols; ++i) ids.push_back(j * board_.cols + i);
  auto none = refinePredictedCorners(image_, board_, off, ids, full->corner_spacing_px, 2.0);
  EXPECT_LT(none.ids.size(), 3u);
}

TEST(BoardDetectTest, BlankImageHasNoBoard) {
  cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  EXPECT_FALSE(detectChessboard(blank, BoardSpec{9, 6, 25}).has_value());
  EXPECT_FALSE(detectPartialChessboard(blank, BoardSpec{9, 6, 25}).has_value());
}

}  // namespace
}  // namespace mvhsi::calib
