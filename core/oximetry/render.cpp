// SPDX-License-Identifier: Apache-2.0
#include "core/oximetry/render.h"

#include <cairo.h>
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>

namespace mvhsi::oximetry {
namespace {

using Lut = std::array<cv::Vec3b, 256>;

const Lut& viridis() {
  static const Lut lut = [] {
    cv::Mat ramp(1, 256, CV_8UC1), bgr;
    for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = static_cast<uint8_t>(i);
    cv::applyColorMap(ramp, bgr, cv::COLORMAP_VIRIDIS);
    Lut l;
    for (int i = 0; i < 256; ++i) l[i] = bgr.at<cv::Vec3b>(0, i);
    return l;
  }();
  return lut;
}

cv::Vec3b lutColour(double f) { return viridis()[std::lround(255.0 * std::clamp(f, 0.0, 1.0))]; }

struct CairoDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
using Surface = std::unique_ptr<cairo_surface_t, CairoDeleter>;
using Context = std::unique_ptr<cairo_t, CairoDeleter>;

constexpr const char* kFont = "DejaVu Sans";
constexpr const char* kMaskedCaption = "masked";

void useFont(cairo_t* cr, double px) {
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, px);
}

// Ink rectangle of `text` drawn with its baseline starting at (x, baseline).
cv::Rect2d inkAt(cairo_t* cr, const std::string& text, double x, double baseline) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return {x + e.x_bearing, baseline + e.y_bearing, e.width, e.height};
}

// Baseline that puts the ink of `text` vertically centred on `y`.
double centredBaseline(cairo_t* cr, const std::string& text, double y) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return y - (e.y_bearing + e.height / 2.0);
}

ColourBarLayout layoutWith(cairo_t* cr, int height, const ColourScale& scale) {
  ColourBarLayout l;
  l.font_px = std::clamp(height / 34.0, 11.0, 40.0);
  useFont(cr, l.font_px);
  const double margin = std::round(0.6 * l.font_px), gap = std::round(0.4 * l.font_px);
  cairo_text_extents_t title;
  cairo_text_extents(cr, scale.title.c_str(), &title);
  l.title = inkAt(cr, scale.title, margin - title.x_bearing, margin - title.y_bearing);
  cairo_text_extents_t digits;
  cairo_text_extents(cr, "100", &digits);
  const double half_label = digits.height / 2.0;
  const double swatch = std::round(l.font_px);
  l.masked_swatch = {margin, height - margin - swatch, swatch, swatch};
  const double bar_top = l.title.br().y + gap + half_label;
  const double bar_bottom = l.masked_swatch.y - gap - half_label;
  l.bar = {margin, std::round(bar_top), std::max(12.0, std::round(l.font_px)),
           std::max(1.0, std::round(bar_bottom - bar_top))};
  const double label_x = l.bar.br().x + std::round(0.55 * l.font_px);
  double right = std::max(l.title.br().x, 0.0);
  for (int v = 0; v <= 100; v += 25) {
    const std::string text = fmt::format("{:g}", scale.lo + (scale.hi - scale.lo) * v / 100.0);
    const double y = l.bar.y + l.bar.height * (1.0 - v / 100.0);
    l.label_values.push_back(v);
    l.label_texts.push_back(text);
    l.labels.push_back(inkAt(cr, text, label_x, centredBaseline(cr, text, y)));
    right = std::max(right, l.labels.back().br().x);
  }
  const double cy = l.masked_swatch.y + swatch / 2.0;
  l.masked_label =
      inkAt(cr, kMaskedCaption, l.masked_swatch.br().x + gap, centredBaseline(cr, kMaskedCaption, cy));
  right = std::max(right, l.masked_label.br().x);
  l.panel_width = static_cast<int>(std::ceil(right + margin));
  return l;
}

void setColour(cairo_t* cr, const cv::Vec3b& bgr) {
  cairo_set_source_rgb(cr, bgr[2] / 255.0, bgr[1] / 255.0, bgr[0] / 255.0);
}

void drawText(cairo_t* cr, const std::string& text, const cv::Rect2d& ink) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  cairo_move_to(cr, ink.x - e.x_bearing, ink.y - e.y_bearing);
  cairo_show_text(cr, text.c_str());
}

// The panel as CV_8UC3 BGR.
cv::Mat drawPanel(int height, bool masked_key, const ColourScale& scale) {
  Surface probe(cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1, 1));
  Context probe_cr(cairo_create(probe.get()));
  const ColourBarLayout l = layoutWith(probe_cr.get(), height, scale);
  Surface surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, l.panel_width, height));
  Context ctx(cairo_create(surface.get()));
  cairo_t* cr = ctx.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  const int top = static_cast<int>(l.bar.y), rows = static_cast<int>(l.bar.height);
  for (int i = 0; i < rows; ++i) {
    setColour(cr, lutColour(1.0 - (i + 0.5) / rows));
    cairo_rectangle(cr, l.bar.x, top + i, l.bar.width, 1);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, l.bar.x + 0.5, l.bar.y + 0.5, l.bar.width - 1, l.bar.height - 1);
  cairo_stroke(cr);
  useFont(cr, l.font_px);
  for (size_t i = 0; i < l.labels.size(); ++i) {
    const double y = std::round(l.bar.y + l.bar.height * (1.0 - l.label_values[i] / 100.0)) + 0.5;
    cairo_move_to(cr, l.bar.br().x, y);
    cairo_line_to(cr, l.bar.br().x + 0.3 * l.font_px, y);
    cairo_stroke(cr);
    drawText(cr, l.label_texts[i], l.labels[i]);
  }
  drawText(cr, scale.title, l.title);
  if (masked_key) {
    setColour(cr, kNoValueColour);
    cairo_rectangle(cr, l.masked_swatch.x, l.masked_swatch.y, l.masked_swatch.width, l.masked_swatch.height);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    drawText(cr, kMaskedCaption, l.masked_label);
  }
  cairo_surface_flush(surface.get());
  const cv::Mat bgrx(height, l.panel_width, CV_8UC4, cairo_image_surface_get_data(surface.get()),
                     static_cast<size_t>(cairo_image_surface_get_stride(surface.get())));
  cv::Mat bgr;
  cv::cvtColor(bgrx, bgr, cv::COLOR_BGRA2BGR);
  return bgr;
}

// 1st and 99th percentiles of the finite values (sampled).
std::pair<float, float> stretchRange(const cv::Mat& img) {
  std::vector<float> v;
  const size_t n = img.total(), step = std::max<size_t>(1, n / 20000);
  for (size_t i = 0; i < n; i += step) {
    const float x = img.ptr<float>()[i];
    if (std::isfinite(x)) v.push_back(x);
  }
  if (v.size() < 2) return {0.0f, 1.0f};
  std::sort(v.begin(), v.end());
  const float lo = v[v.size() / 100], hi = v[v.size() * 99 / 100];
  return {lo, hi > lo ? hi : lo + 1.0f};
}

}  // namespace

cv::Vec3b sto2Colour(float sto2) {
  if (!std::isfinite(sto2)) return kNoValueColour;
  return lutColour(sto2);
}

ColourBarLayout colourBarLayout(int height, const ColourScale& scale) {
  Surface probe(cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1, 1));
  Context cr(cairo_create(probe.get()));
  return layoutWith(cr.get(), height, scale);
}

cv::Mat withColourBar(const cv::Mat& image, bool masked_key, const ColourScale& scale) {
  CV_Assert(image.type() == CV_8UC3);
  cv::Mat out;
  cv::hconcat(image, drawPanel(image.rows, masked_key, scale), out);
  return out;
}

cv::Mat withTitle(const cv::Mat& image, const std::string& title) {
  CV_Assert(image.type() == CV_8UC3);
  const double font_px = std::clamp(image.rows / 30.0, 12.0, 32.0);
  const int strip = static_cast<int>(std::ceil(2.0 * font_px));
  Surface surface(cairo_image_surface_create(CAIRO_FORMAT_RGB24, image.cols, strip));
  Context ctx(cairo_create(surface.get()));
  cairo_t* cr = ctx.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_set_source_rgb(cr, 0, 0, 0);
  useFont(cr, font_px);
  cairo_move_to(cr, std::round(0.6 * font_px), centredBaseline(cr, title, strip / 2.0));
  cairo_show_text(cr, title.c_str());
  cairo_surface_flush(surface.get());
  const cv::Mat bgrx(strip, image.cols, CV_8UC4, cairo_image_surface_get_data(surface.get()),
                     static_cast<size_t>(cairo_image_surface_get_stride(surface.get())));
  cv::Mat top, out;
  cv::cvtColor(bgrx, top, cv::COLOR_BGRA2BGR);
  cv::vconcat(top, image, out);
  return out;
}

cv::Mat colourise(const cv::Mat& sto2, const cv::Mat& background) {
  CV_Assert(sto2.type() == CV_32FC1);
  const bool grey = !background.empty() && background.size() == sto2.size() && background.type() == CV_32FC1;
  const auto [lo, hi] = grey ? stretchRange(background) : std::pair<float, float>{0.0f, 1.0f};
  // Masked pixels in a muted grey range, so they read as "no value", not as part of the colour scale.
  const float gain = 150.0f / (hi - lo);
  cv::Mat map(sto2.size(), CV_8UC3);
  for (int y = 0; y < sto2.rows; ++y) {
    const float* s = sto2.ptr<float>(y);
    const float* b = grey ? background.ptr<float>(y) : nullptr;
    cv::Vec3b* d = map.ptr<cv::Vec3b>(y);
    for (int x = 0; x < sto2.cols; ++x) {
      if (std::isfinite(s[x])) {
        d[x] = lutColour(s[x]);
      } else if (b && std::isfinite(b[x])) {
        const uint8_t g = cv::saturate_cast<uint8_t>(60.0f + gain * (b[x] - lo));
        d[x] = cv::Vec3b(g, g, g);
      } else {
        d[x] = kNoValueColour;
      }
    }
  }
  return map;
}

cv::Mat renderSto2(const cv::Mat& sto2, const cv::Mat& background) {
  cv::Mat map = colourise(sto2, background);
  const int h = std::max(sto2.rows, 200);
  const double scale = static_cast<double>(h) / std::max(sto2.rows, 1);
  if (scale != 1.0) cv::resize(map, map, cv::Size(), scale, scale, cv::INTER_NEAREST);
  return withColourBar(map);
}

}  // namespace mvhsi::oximetry
