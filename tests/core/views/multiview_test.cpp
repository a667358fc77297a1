// SPDX-License-Identifier: Apache-2.0
#include "core/views/multiview.h"

#include <gtest/gtest.h>

namespace mvhsi::views {
namespace {

TEST(MultiviewTest, NominalLayoutIsThePapersThirds) {
  const ViewLayout l = nominalLayout({4288, 2848});
  EXPECT_EQ(l.roi[0], cv::Rect(1429, 709, 1429, 1429));  // the paper's 1429×1429 centre view
  EXPECT_EQ(l.roi[1].width, 1429);
  EXPECT_EQ(l.roi[3].height, 709);  // top/bottom are what the sensor height leaves
  EXPECT_EQ(l.roi[4].y + l.roi[4].height, 2848);
}

TEST(MultiviewTest, SplitCropsAndFlipsTheMirrorViews) {
  cv::Mat img(2848, 4288, CV_16UC3);
  cv::randu(img, 0, 65535);
  const ViewLayout l = nominalLayout(img.size());
  auto mv = splitMultiview(img, l);
  ASSERT_TRUE(mv.ok()) << mv.status();
  for (View v : kAllViews) {
    const cv::Mat& view = mv->view[static_cast<size_t>(viewIndex(v))];
    EXPECT_EQ(view.type(), img.type());
    EXPECT_EQ(view.size(), l.roi[static_cast<size_t>(viewIndex(v))].size());
    // Every view pixel is the full-image pixel viewToFull says it is.
    for (const cv::Point q : {cv::Point(0, 0), cv::Point(view.cols - 1, 3), cv::Point(5, view.rows - 1)}) {
      const cv::Point2d f = viewToFull(l, v, cv::Point2d(q.x, q.y));
      EXPECT_EQ(view.at<cv::Vec3w>(q), img.at<cv::Vec3w>(cvRound(f.y), cvRound(f.x))) << viewName(v);
      const cv::Point2d back = fullToView(l, v, f);
      EXPECT_EQ(back, cv::Point2d(q.x, q.y));
    }
  }
  // The left view is mirrored: its first column is the column next to the centre view.
  EXPECT_EQ(viewToFull(l, View::kLeft, {0, 0}).x, l.roi[1].width - 1);
  EXPECT_EQ(viewToFull(l, View::kTop, {0, 0}).y, l.roi[3].height - 1);
}

TEST(MultiviewTest, WrongImageSizeIsAClearError) {
  const ViewLayout l = nominalLayout({4288, 2848});
  auto r = splitMultiview(cv::Mat(2000, 3000, CV_8UC3), l);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(r.status()).find("3000×2000"), std::string::npos);
  EXPECT_NE(messageOf(r.status()).find("4288×2848"), std::string::npos);
  ViewLayout broken = l;
  broken.roi[2] = cv::Rect(4000, 0, 1000, 100);
  auto b = splitMultiview(cv::Mat(2848, 4288, CV_8UC3), broken);
  EXPECT_EQ(b.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(messageOf(b.status()).find("right"), std::string::npos);
  EXPECT_EQ(parseView("top").value(), View::kTop);
  EXPECT_FALSE(parseView("diagonal").ok());
}

}  // namespace
}  // namespace mvhsi::views
