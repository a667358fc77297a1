// SPDX-License-Identifier: Apache-2.0
#include "sim/variable_blur.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "sim/parallel.h"

namespace mvhsi::sim {

VariableBlur::VariableBlur(const cv::Mat& img, const cv::Mat& sigma) : img_(img), sigma_(sigma) {
  double smin, smax;
  cv::minMaxLoc(sigma, &smin, &smax);
  if (smax < 0.05) {
    identity_ = true;
    return;
  }
  if (smin >= 0.25 && smax / smin < 1.15) {
    levels_ = {0.5 * (smin + smax)};
  } else {
    // Level 0 is "no blur" when some pixels need less than 0.25 px (a narrower Gaussian is a delta at pixel
    // sampling); the rest step by ×1.4, fine enough that blending two neighbours stays within ~1 % of the
    // true Gaussian's width.
    double l = smin < 0.25 ? 0.0 : smin;
    levels_.push_back(l);
    if (l == 0.0) l = 0.25;
    while (levels_.back() < smax) {
      levels_.push_back(std::max(l, levels_.back() * 1.4));
      l = levels_.back() * 1.4;
    }
  }
}

void VariableBlur::rows(int y0, int y1, cv::Mat* out) const {
  const int h = img_.rows, w = img_.cols;
  if (identity_) {
    img_.rowRange(y0, y1).copyTo(*out);
    return;
  }
  out->create(y1 - y0, w, img_.type());
  out->setTo(0);
  const int ch = img_.channels();
  const bool single = levels_.size() == 1;
  cv::Mat blurred;
  // Column tiles: σ follows depth, which is smooth within a view, so a tile needs only the one or two
  // levels bracketing its own σ range instead of all of them (the board shots span 0.6–2.7 px: six levels
  // over the whole strip). Each level reads the source over its own kernel radius only, so every
  // output pixel sees exactly the neighbours it would see in a whole-image blur.
  constexpr int kTile = 256;
  for (int x0 = 0; x0 < w; x0 += kTile) {
    const int x1 = std::min(w, x0 + kTile);
    size_t k_first = 0, k_last = levels_.size() - 1;
    if (!single) {
      double smin, smax;
      cv::minMaxLoc(sigma_(cv::Range(y0, y1), cv::Range(x0, x1)), &smin, &smax);
      smin = std::clamp(smin, levels_.front(), levels_.back());
      smax = std::clamp(smax, levels_.front(), levels_.back());
      // A pixel with σ in (levels[k−1], levels[k+1]) takes weight from level k.
      while (k_first + 1 < levels_.size() && levels_[k_first + 1] <= smin) ++k_first;
      while (k_last > 0 && levels_[k_last - 1] >= smax) --k_last;
    }
    for (size_t k = k_first; k <= k_last; ++k) {
      const int r = levels_[k] > 0 ? int(std::ceil(3.5 * levels_[k])) : 0;
      const int ya = std::max(0, y0 - r), yb = std::min(h, y1 + r);
      const int xa = std::max(0, x0 - r), xb = std::min(w, x1 + r);
      const cv::Mat src = img_(cv::Range(ya, yb), cv::Range(xa, xb));
      // The unblurred level reads the source itself; the blurred levels go to their own buffer, never to a
      // header of the source (GaussianBlur would then write into the shared input image: each level would
      // blur the previous one again and neighbouring strips' halo rows would change).
      if (r > 0) {
        // ISOLATED: the margin rows and columns are real pixels; reflection happens only at the true image
        // border (where the margin is cut).
        cv::GaussianBlur(src, blurred, cv::Size(2 * r + 1, 2 * r + 1), levels_[k], levels_[k],
                         cv::BORDER_REFLECT | cv::BORDER_ISOLATED);
      }
      const cv::Mat& b = r > 0 ? blurred : src;
      const double lo = k > 0 ? levels_[k - 1] : levels_[k];
      const double mid = levels_[k];
      const double hi = k + 1 < levels_.size() ? levels_[k + 1] : levels_[k];
      for (int y = y0; y < y1; ++y) {
        const float* sg = sigma_.ptr<float>(y);
        const float* bs = b.ptr<float>(y - ya) + size_t(x0 - xa) * ch;
        float* dst = out->ptr<float>(y - y0);
        for (int x = x0; x < x1; ++x) {
          double wt = 1.0;
          if (!single) {
            const double sv = std::clamp(double(sg[x]), levels_.front(), levels_.back());
            wt = 0;
            if (sv <= mid && sv >= lo)
              wt = mid > lo ? (sv - lo) / (mid - lo) : 1.0;
            else if (sv > mid && sv <= hi)
              wt = (hi - sv) / (hi - mid);
            if (k == 0 && sv <= mid) wt = 1.0;
            if (wt <= 0) continue;
          }
          const float* px = bs + size_t(x - x0) * ch;
          for (int c = 0; c < ch; ++c) dst[x * ch + c] += float(wt) * px[c];
        }
      }
    }
  }
}

cv::Mat VariableBlur::all() const {
  cv::Mat out(img_.size(), img_.type());
  constexpr int kStrip = 64;
  const int n = (img_.rows + kStrip - 1) / kStrip;
  parallelItems(n, [&](int i, int) {
    const int y0 = i * kStrip, y1 = std::min(img_.rows, y0 + kStrip);
    cv::Mat rows;
    this->rows(y0, y1, &rows);
    rows.copyTo(out.rowRange(y0, y1));
  });
  return out;
}

}  // namespace mvhsi::sim
