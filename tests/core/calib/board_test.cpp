// SPDX-License-Identifier: Apache-2.0
#include "core/calib/board.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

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
              full->corners[k + board_.cols + 1]) *
             0.25f;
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

// An X-corner rendered like the simulator's clean shots: exact pixel-area coverage (no optical blur),
// 8-bit. Edge 1 through c along angle a1, edge 2 along a2 (not perpendicular: a foreshortened board); edge
// 1 bent into a circle of radius `bend_px` tangent to it when finite (a curved board seen at an angle).
cv::Mat sharpCorner(cv::Point2d c, double a1, double a2, double bend_px = 0) {
  const int S = 120, sub = 40;
  const cv::Point2d d1(std::cos(a1), std::sin(a1)), d2(std::cos(a2), std::sin(a2));
  const cv::Point2d n1(-d1.y, d1.x), centre = c + bend_px * n1;
  auto side1 = [&](const cv::Point2d& p) {
    return bend_px > 0 ? bend_px - cv::norm(p - centre) : n1.dot(p - c);
  };
  auto value = [&](const cv::Point2d& p) {
    const bool s1 = side1(p) > 0, s2 = d2.x * (p.y - c.y) - d2.y * (p.x - c.x) > 0;
    return s1 == s2 ? 200.0 : 20.0;
  };
  cv::Mat img(S, S, CV_8UC1);
  for (int y = 0; y < S; ++y)
    for (int x = 0; x < S; ++x) {
      const cv::Point2d p(x, y);
      const double e2 = std::abs(d2.x * (p.y - c.y) - d2.y * (p.x - c.x));
      double v = value(p);
      if (std::abs(side1(p)) < 1.0 || e2 < 1.0) {  // pixel crossed by an edge: integrate its area
        double acc = 0;
        for (int b = 0; b < sub; ++b)
          for (int a = 0; a < sub; ++a) acc += value({x - 0.5 + (a + 0.5) / sub, y - 0.5 + (b + 0.5) / sub});
        v = acc / (sub * sub);
      }
      img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(std::lround(v));
    }
  return img;
}

struct LocalisationErrors {
  double subpix_max = 0, saddle_max = 0;
  cv::Point2d saddle_mean;
};

LocalisationErrors localise(double a1, double a2, double bend_px) {
  LocalisationErrors e;
  int n = 0;
  for (int k = 0; k < 25; ++k) {  // sub-pixel phases over a 5×5 grid of the pixel
    const cv::Point2d c(60 + 0.1 + 0.2 * (k % 5), 60 + 0.1 + 0.2 * (k / 5));
    const cv::Mat img = sharpCorner(c, a1, a2, bend_px);
    std::vector<cv::Point2f> q{cv::Point2f(60.4f, 60.6f)};
    cv::cornerSubPix(img, q, cv::Size(23, 23), cv::Size(-1, -1), cv::TermCriteria(3, 60, 1e-4));
    e.subpix_max = std::max(e.subpix_max, cv::norm(cv::Point2d(q[0]) - c));
    cv::Point2f s = q[0];
    EXPECT_TRUE(refineSaddlePoint(img, &s));
    e.saddle_max = std::max(e.saddle_max, cv::norm(cv::Point2d(s) - c));
    e.saddle_mean += cv::Point2d(s) - c, ++n;
  }
  e.saddle_mean /= n;
  return e;
}

// A corner as the simulator's clean shots show it, against the bars of the two localisers: cornerSubPix alone
// errs by up to `subpix_min` or more depending on the pixel phase (and, on curved edges, is pulled towards
// the bend's inside by its window of ~0.3 of the square spacing); the saddle point, with its few-pixel
// support, stays within `saddle_max` (and its mean within `mean_max` where given).
struct SharpCornerCase {
  const char* name;
  double a1, a2, bend_px;
  double subpix_min, saddle_max;
  std::optional<double> mean_max;
};

class CornerLocalisationTest : public ::testing::TestWithParam<SharpCornerCase> {};

TEST_P(CornerLocalisationTest, SaddlePointCutsTheBiasOfCornerSubPix) {
  const SharpCornerCase& c = GetParam();
  const auto e = localise(c.a1, c.a2, c.bend_px);
  std::printf("%s: cornerSubPix max error %.4f px, saddle point max %.4f px, mean (%+.4f, %+.4f)\n", c.name,
              e.subpix_max, e.saddle_max, e.saddle_mean.x, e.saddle_mean.y);
  EXPECT_GT(e.subpix_max, c.subpix_min);  // the bias cornerSubPix alone leaves
  EXPECT_LT(e.saddle_max, c.saddle_max);
  if (c.mean_max) {
    EXPECT_LT(cv::norm(e.saddle_mean), *c.mean_max);
  }
}

INSTANTIATE_TEST_SUITE_P(SharpCorners, CornerLocalisationTest,
                         ::testing::Values(
                             // The pixel-phase bias of sharp (unblurred, box-filtered) edges: cornerSubPix
                             // 0.07 px, saddle point 0.015 px.
                             SharpCornerCase{"PixelPhase", 0.3, 0.3 + 1.25, 0, 0.05, 0.02, std::nullopt},
                             // Curved edges (a cylinder seen obliquely through a mirror, radius 1500 px):
                             // cornerSubPix 0.115 px, saddle point 0.023 px with a mean error of 0.003 px.
                             SharpCornerCase{"CurvedEdge", 0.2, 0.2 + 1.4, 1500, 0.08, 0.03, 0.01}),
                         [](const ::testing::TestParamInfo<SharpCornerCase>& info) {
                           return std::string(info.param.name);
                         });

TEST(SaddlePointTest, NoSaddleInAFlatOrEdgeOnlyPatch) {
  cv::Mat flat(60, 60, CV_8UC1, cv::Scalar(128));
  cv::Point2f p(30.3f, 29.8f);
  EXPECT_FALSE(refineSaddlePoint(flat, &p));
  EXPECT_EQ(p, cv::Point2f(30.3f, 29.8f));
  cv::Mat edge(60, 60, CV_8UC1, cv::Scalar(20));
  edge.colRange(30, 60).setTo(200);
  EXPECT_FALSE(refineSaddlePoint(edge, &p));
  cv::Point2f border(2.f, 30.f);  // support leaves the image
  EXPECT_FALSE(refineSaddlePoint(edge, &border));
}

}  // namespace
}  // namespace mvhsi::calib
