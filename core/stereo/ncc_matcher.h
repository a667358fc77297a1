// SPDX-License-Identifier: Apache-2.0
// The paper's matcher (section 2.2.4): zero-mean normalised cross-correlation over a square window, sub-pixel
// refinement on the correlation curve and a left–right cross-check that marks occlusions. docs/stereo.md
// describes the algorithm, its cost and its measured accuracy.
#pragma once

#include <string>

#include "core/stereo/stereo_matcher.h"

namespace mvhsi::stereo {

// How the integer peak of the NCC curve is refined from the peak and its two neighbours (docs/stereo.md has
// the measured comparison). The NCC peak of natural, band-limited texture is close to a Gaussian, so the
// Gaussian fit is nearly free of pixel-locking (bias ≤ 0.01 px) where the parabola pulls estimates towards
// integers (±0.02…0.05 px) and the V-fit, made for SAD's cusp, pushes them towards half-integers.
enum class SubpixelFit {
  kGaussian,     // parabola on log(ncc) (default); falls back to kParabola when a sample is ≤ 0
  kParabola,     // vertex of the parabola through the three samples
  kEquiangular,  // symmetric V (equal slopes) through the same samples
};

// Which compiled kernel runs; kAuto picks the widest the CPU supports. All give the same result up to float
// rounding (FMA contraction), which tests check.
enum class NccKernel { kAuto, kGeneric, kAvx2, kAvx512 };
bool nccKernelSupported(NccKernel kernel);

struct NccOptions {
  SubpixelFit fit = SubpixelFit::kGaussian;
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
// - The cross-check rejects occlusions, not matches outside the search range: a smooth texture's NCC has
//   coherent false maxima that are consistent both ways. Their score is low (≈ 0.3–0.5 against ≈ 0.99 for
//   true matches on good texture), so min_score (e.g. 0.7) is the guard when the range may be too narrow.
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
