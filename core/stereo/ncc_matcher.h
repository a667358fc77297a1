// SPDX-License-Identifier: Apache-2.0
// The paper's matcher (section 2.2.4): zero-mean normalised cross-correlation over a square window, sub-pixel
// refinement on the correlation curve and a left–right cross-check that marks occlusions. docs/stereo.md
// describes the algorithm, its cost and its measured accuracy.
#pragma once

#include <string>

#include "core/stereo/stereo_matcher.h"

namespace mvhsi::stereo {

// How the integer peak of the NCC curve is refined (docs/stereo.md compares them).
enum class SubpixelFit {
  kParabola,     // vertex of the parabola through the peak and its two neighbours
  kEquiangular,  // symmetric V (equal slopes) through the same three samples
  kGaussian,     // parabola on log(ncc); falls back to kParabola when a sample is ≤ 0
};

// Which compiled kernel runs; kAuto picks the widest the CPU supports. All give the same result up to float
// rounding (FMA contraction), which tests check.
enum class NccKernel { kAuto, kGeneric, kAvx2, kAvx512 };
bool nccKernelSupported(NccKernel kernel);

struct NccOptions {
  SubpixelFit fit = SubpixelFit::kParabola;
  NccKernel kernel = NccKernel::kAuto;
};

// "ncc". match() semantics beyond StereoMatcher:
// - A pixel is evaluated when its window lies inside the image horizontally (top/bottom rows are reflected);
//   a disparity is a candidate when the right window lies inside the image too.
// - Invalid (NaN, valid = 0): no candidate; textureless window (σ numerically 0, or < min_texture grey
//   levels); best NCC < min_score; the peak on the boundary of the search range or next to an unavailable
//   candidate (not a confirmed maximum: widen the range); uniqueness failure — with cost 1 − NCC, the best
//   cost times (1 + uniqueness_ratio) must stay below every cost outside ±1 px; cross-check failure —
//   |d_left − d_right(x − d_left)| > cross_check_tolerance_px on the integer peaks.
// - score: NCC of the integer peak wherever a candidate existed (also where a check failed), else NaN.
class NccMatcher final : public StereoMatcher {
 public:
  explicit NccMatcher(NccOptions options = {}) : options_(options) {}
  std::string name() const override { return "ncc"; }
  StatusOr<DisparityMap> match(const cv::Mat& left, const cv::Mat& right, const MatchParams& params) override;

 private:
  NccOptions options_;
};

}  // namespace mvhsi::stereo
