// SPDX-License-Identifier: Apache-2.0
// Band-limited random albedo textures: paper grain / print texture of calibration boards and the skin
// texture (before and after sub-surface-scattering blur). A texture is a periodic tile of zero-mean,
// unit-RMS values on a square texel grid in surface coordinates (mm), with a mip chain so a pixel samples
// the texture pre-filtered to its footprint (no aliasing that would differ between views).
#pragma once

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "sim/camera_model.h"

namespace mvhsi::sim {

struct NoiseComponent {
  double sigma_mm;  // Gaussian correlation scale (low-pass σ of white noise)
  double weight;    // relative RMS of this component
};

class NoiseTexture {
 public:
  NoiseTexture() = default;
  // size: texels per side (power of two), texel_mm: texel pitch. The sum of components is normalised to
  // unit RMS. Deterministic in seed.
  static NoiseTexture generate(int size, double texel_mm, const std::vector<NoiseComponent>& components,
                               uint64_t seed);
  // A copy blurred with an extra Gaussian of σ = blur_mm (sub-surface scattering). RMS is NOT renormalised:
  // the blur lowers the contrast, which is the physical effect.
  NoiseTexture blurred(double blur_mm) const;

  bool empty() const { return levels_.empty(); }
  // Value at surface point uv (mm), filtered to a footprint of `footprint_mm` (pixel size on the surface).
  float sample(const Vec2& uv, double footprint_mm) const;
  double texelMm() const { return texel_mm_; }
  double rms() const;

 private:
  friend class NoiseTextureStack;
  float sampleLevel(int level, double u, double v) const;
  void buildMips();
  double texel_mm_ = 0.0;
  std::vector<cv::Mat> levels_;  // CV_32F, level l has texel 2^l · texel_mm (Gaussian pre-filtered)
};

// Up to four textures of one size and texel pitch, interleaved texel by texel and sampled together: one
// level choice and one set of tap addresses serve all of them, where sampling each separately would repeat
// both (the skin's fine texture and its three scattering-blurred deep channels are ~15 % of a wound shot).
// Channel k of sample() equals textures[k]->sample() bit for bit; a null texture gives a channel of 0.
class NoiseTextureStack {
 public:
  static constexpr int kChannels = 4;
  NoiseTextureStack() = default;
  // Empty (and false from ok()) when the non-null textures differ in size or texel pitch, or all are null.
  explicit NoiseTextureStack(const std::array<const NoiseTexture*, kChannels>& textures);
  bool ok() const { return !levels_.empty(); }
  void sample(const Vec2& uv, double footprint_mm, float out[kChannels]) const;

 private:
  void sampleLevel(int level, double u, double v, float out[kChannels]) const;
  double texel_mm_ = 0.0;
  std::vector<cv::Mat> levels_;  // CV_32FC4
};

}  // namespace mvhsi::sim
