// SPDX-License-Identifier: Apache-2.0
// The StO2 figures: viridis colours, neutral grey for masked pixels, and a colour bar whose text (cairo,
// DejaVu Sans) is legible and never overlaps, at every picture height the pipeline writes.
#include "core/oximetry/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace mvhsi::oximetry {
namespace {

bool grey(const cv::Vec3b& c) { return c[0] == c[1] && c[1] == c[2]; }

// CIE L* of an sRGB colour (BGR order).
double lightness(const cv::Vec3b& bgr) {
  auto lin = [](double c) {
    c /= 255.0;
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
  };
  const double y = 0.2126 * lin(bgr[2]) + 0.7152 * lin(bgr[1]) + 0.0722 * lin(bgr[0]);
  return y > 216.0 / 24389.0 ? 116.0 * std::cbrt(y) - 16.0 : y * 24389.0 / 27.0;
}

TEST(Sto2Render, ViridisIsPerceptuallyOrderedAndNeverGrey) {
  cv::Mat ramp(1, 256, CV_8UC1), ref;
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = static_cast<uint8_t>(i);
  cv::applyColorMap(ramp, ref, cv::COLORMAP_VIRIDIS);
  EXPECT_EQ(sto2Colour(0.0f), ref.at<cv::Vec3b>(0, 0));
  EXPECT_EQ(sto2Colour(1.0f), ref.at<cv::Vec3b>(0, 255));
  EXPECT_EQ(sto2Colour(-0.3f), sto2Colour(0.0f));  // clamped
  EXPECT_EQ(sto2Colour(std::nanf("")), kNoValueColour);
  EXPECT_TRUE(grey(kNoValueColour));
  double previous = -1.0;
  for (int i = 0; i <= 100; ++i) {
    const cv::Vec3b c = sto2Colour(i / 100.0f);
    EXPECT_FALSE(grey(c)) << i << " %";  // a masked pixel can never be mistaken for a value
    // Lightness rises monotonically (viridis: L* 33 → 92), so higher StO2 always reads lighter.
    const double l = lightness(c);
    EXPECT_GE(l, previous) << i << " %";
    previous = l;
  }
  EXPECT_GT(lightness(sto2Colour(1.0f)) - lightness(sto2Colour(0.0f)), 50.0);
}

TEST(Sto2Render, ColourBarTextIsLegibleAndNeverOverlaps) {
  for (int h : {200, 480, 1024, 1408, 3000}) {
    const ColourBarLayout l = colourBarLayout(h);
    SCOPED_TRACE(h);
    std::vector<cv::Rect2d> parts = l.labels;
    parts.push_back(l.title);
    parts.push_back(l.masked_swatch);
    parts.push_back(l.masked_label);
    parts.push_back(l.bar);
    const cv::Rect2d panel(0, 0, l.panel_width, h);
    for (size_t i = 0; i < parts.size(); ++i) {
      EXPECT_GT(parts[i].area(), 0.0) << i;  // the font was found and measured
      EXPECT_EQ((parts[i] & panel).area(), parts[i].area()) << i << " leaves the panel";
      for (size_t j = i + 1; j < parts.size(); ++j) {
        // Labels sit beside the bar, everything else apart from everything.
        const bool label_and_bar = i < l.labels.size() && j == parts.size() - 1;
        if (!label_and_bar) {
          EXPECT_EQ((parts[i] & parts[j]).area(), 0.0) << i << " overlaps " << j;
        }
      }
    }
    // Legible: digits at least 8 px tall (11 px font at the smallest picture), growing with the picture.
    EXPECT_GE(l.labels.front().height, 8.0);
    EXPECT_GE(l.font_px, std::min(40.0, h / 34.0) - 1e-9);
    // 100 % at the top, 0 % at the bottom, every label beside its tick.
    ASSERT_EQ(l.label_values.size(), 5u);
    for (size_t i = 0; i < l.labels.size(); ++i) {
      const double tick = l.bar.y + l.bar.height * (1.0 - l.label_values[i] / 100.0);
      EXPECT_NEAR(l.labels[i].y + l.labels[i].height / 2.0, tick, 0.5) << l.label_values[i];
      EXPECT_GT(l.labels[i].x, l.bar.br().x);
    }
    EXPECT_LE(l.title.br().y, l.labels.back().y);  // the title above the 100 % label
  }
}

TEST(Sto2Render, MaskedPixelsAreNeutralAndTheBarShowsTheMap) {
  cv::Mat s(300, 200, CV_32F), background(300, 200, CV_32F);
  for (int x = 0; x < 200; ++x) s.col(x).setTo(x / 199.0f);
  for (int y = 0; y < 300; ++y) background.row(y).setTo(0.1f + y / 600.0f);
  s(cv::Rect(20, 30, 40, 50)).setTo(std::nanf(""));
  const cv::Mat plain = renderSto2(s), over = renderSto2(s, background);
  ASSERT_EQ(plain.type(), CV_8UC3);
  EXPECT_EQ(plain.rows, 300);
  EXPECT_EQ(plain.cols, 200 + colourBarLayout(300).panel_width);
  for (int y = 30; y < 80; ++y) {
    for (int x = 20; x < 60; ++x) {
      EXPECT_EQ(plain.at<cv::Vec3b>(y, x), kNoValueColour);
      ASSERT_TRUE(grey(over.at<cv::Vec3b>(y, x))) << x << "," << y;
    }
  }
  // With a background the masked pixels keep its shading (brighter rows lighter).
  EXPECT_GT(over.at<cv::Vec3b>(79, 30)[0], over.at<cv::Vec3b>(30, 30)[0]);
  EXPECT_EQ(plain.at<cv::Vec3b>(150, 199), sto2Colour(1.0f));
  // The bar: viridis from the top (100 %) to the bottom (0 %).
  const ColourBarLayout l = colourBarLayout(300);
  const int bx = 200 + static_cast<int>(l.bar.x + l.bar.width / 2);
  const cv::Vec3b top = plain.at<cv::Vec3b>(static_cast<int>(l.bar.y) + 2, bx);
  const cv::Vec3b bottom = plain.at<cv::Vec3b>(static_cast<int>(l.bar.br().y) - 3, bx);
  EXPECT_LE(cv::norm(cv::Vec3d(top) - cv::Vec3d(sto2Colour(1.0f))), 12.0);
  EXPECT_LE(cv::norm(cv::Vec3d(bottom) - cv::Vec3d(sto2Colour(0.0f))), 12.0);
  // Small maps are scaled up to ≥ 200 rows.
  EXPECT_EQ(renderSto2(cv::Mat(50, 80, CV_32F, cv::Scalar(0.5))).rows, 200);
}

// Another quantity's bar (the report's per-vertex desaturation) labels its own range and title, at the same
// places as StO2's; a wider title widens the panel.
TEST(Sto2Render, ColourScaleLabelsItsOwnRange) {
  EXPECT_EQ(colourBarLayout(300).label_texts, (std::vector<std::string>{"0", "25", "50", "75", "100"}));
  const ColourScale depth{"Desaturation (StO\u2082 %)", 0, 40};
  const ColourBarLayout l = colourBarLayout(300, depth);
  EXPECT_EQ(l.label_texts, (std::vector<std::string>{"0", "10", "20", "30", "40"}));
  EXPECT_EQ(l.label_values, colourBarLayout(300).label_values);
  EXPECT_GT(l.panel_width, colourBarLayout(300).panel_width);
  EXPECT_EQ(withColourBar(cv::Mat(300, 10, CV_8UC3), true, depth).cols, 10 + l.panel_width);
}

}  // namespace
}  // namespace mvhsi::oximetry
