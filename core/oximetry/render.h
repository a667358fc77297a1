// SPDX-License-Identifier: Apache-2.0
// Colour-mapped StO2 pictures for people. The colour map is viridis (perceptually uniform, readable by
// colour-blind viewers and in greyscale print; OpenCV's COLORMAP_VIRIDIS table), dark blue-violet = 0 %,
// yellow = 100 %. Pixels without a StO2 value (masked: background, highlights, saturation, poor fits) are
// neutral grey (R = G = B), a colour viridis never takes. Text is drawn by cairo with the DejaVu Sans font.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mvhsi::oximetry {

// BGR colour for pixels and vertices without a StO2 value.
inline const cv::Vec3b kNoValueColour(128, 128, 128);

// BGR colour of a StO2 fraction (clamped to [0, 1]) on viridis; kNoValueColour for NaN.
cv::Vec3b sto2Colour(float sto2);

// What a colour bar shows: its title and the values at its bottom and top, viridis running between them
// (the default is StO2's; another quantity, e.g. a per-vertex desaturation, brings its own).
struct ColourScale {
  std::string title = "StO\u2082 (%)";
  double lo = 0, hi = 100;
};

// Where the colour bar panel puts its parts, in output-image pixels (x from the panel's left edge).
struct ColourBarLayout {
  int panel_width = 0;
  double font_px = 0.0;                    // font size (em height)
  cv::Rect2d bar;                          // the colour ramp: 100 % at the top, 0 % at the bottom
  cv::Rect2d title;                        // "StO₂ (%)" (the scale's title) above it
  std::vector<int> label_values;           // where the labels are: 0, 25, …, 100 % of the bar
  std::vector<std::string> label_texts;    // what they say (the scale's values there)
  std::vector<cv::Rect2d> labels;          // ink extents of each label, in label_values order
  cv::Rect2d masked_swatch, masked_label;  // the grey swatch and its "masked" caption, below the bar
};

// The panel's layout for an image `height` rows high, from the font's measured text extents.
ColourBarLayout colourBarLayout(int height, const ColourScale& scale = {});

// `image` (CV_8UC3 BGR) with the colour bar panel appended on its right. `masked_key`: explain the grey of
// masked pixels under the bar (off for overlays, where masked pixels show the photograph).
cv::Mat withColourBar(const cv::Mat& image, bool masked_key = true, const ColourScale& scale = {});

// `image` (CV_8UC3 BGR) with `title` written on a white strip above it.
cv::Mat withTitle(const cv::Mat& image, const std::string& title);

// StO2 colours where `sto2` (CV_32FC1 fraction) is finite; elsewhere neutral grey: the `background` image's
// brightness (CV_32FC1, reflectance-like, any scale: stretched to its 1st–99th percentile) when given, so the
// anatomy stays visible, else kNoValueColour.
cv::Mat colourise(const cv::Mat& sto2, const cv::Mat& background = {});

// The map as an 8-bit BGR picture, scaled to ≥ 200 rows, with the colour bar on its right.
cv::Mat renderSto2(const cv::Mat& sto2, const cv::Mat& background = {});

}  // namespace mvhsi::oximetry
