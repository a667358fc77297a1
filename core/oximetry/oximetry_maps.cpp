// SPDX-License-Identifier: Apache-2.0
// The per-pixel hot loop of computeOximetry. Pixels are processed in blocks of kBlock along a row, one band
// or fit row at a time, so every inner loop runs over contiguous pixels and the compiler vectorises it (this
// file is built with -O3; on x86-64 an AVX2+FMA clone is selected at load time when the CPU has it).
#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <opencv2/core.hpp>
#include <vector>

#include "core/oximetry/oximetry.h"
#include "core/spectral/reflectance.h"

namespace mvhsi::oximetry {
namespace {

constexpr int kBlock = 128;

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(__SANITIZE_THREAD__)
#define MVHSI_OXI_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define MVHSI_OXI_CLONES
#endif

// log2 for normal positive floats (the caller clamps to [1e-4, 2]): split x = m·2^e with m in [√½, √2), then
// log2 m = (2/ln2)·atanh(t), t = (m−1)/(m+1), |t| ≤ 0.172, by its odd series to t⁹ (truncation < 1e-9, below
// float rounding). Branch-free so it vectorises.
[[gnu::always_inline]] inline float fastLog2(float x) {
  const uint32_t bits = std::bit_cast<uint32_t>(x);
  int32_t e = static_cast<int32_t>((bits >> 23) & 0xffu) - 127;
  float m = std::bit_cast<float>((bits & 0x007fffffu) | 0x3f800000u);  // [1, 2)
  const bool big = m > 1.41421356f;
  m = big ? m * 0.5f : m;
  e += big ? 1 : 0;
  const float t = (m - 1.0f) / (m + 1.0f);
  const float t2 = t * t;
  const float p =
      t * (2.88539008f + t2 * (0.961796694f + t2 * (0.577078016f + t2 * (0.412198583f + t2 * 0.320598898f))));
  return static_cast<float>(e) + p;
}

struct RowIo {
  const float* const* bands;  // n row pointers (model band order)
  const uint8_t* quality_in;  // calibration flags, or a row of zeros
  float* sto2;
  float* thb;
  float* residual;
  uint8_t* quality_out;
};

MVHSI_OXI_CLONES
void processRow(const OximetryModel::Kernel& k, const RowIo& io, int width,
                float* y /* m × kBlock scratch */) {
  constexpr float kLo = 1e-4f, kHi = 2.0f;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int n = k.n, m = k.m;
  alignas(64) float L[kBlock];
  alignas(64) float c1u[kBlock], c2u[kBlock], s1[kBlock], s2[kBlock], yy[kBlock];
  alignas(64) uint8_t bad[kBlock];  // kQualityNonPositive / kQualityNonFinite bits
  for (int x0 = 0; x0 < width; x0 += kBlock) {
    const int len = std::min(kBlock, width - x0);
    for (int x = 0; x < len; ++x) bad[x] = 0;
    std::fill(y, y + static_cast<size_t>(m) * kBlock, 0.0f);
    for (int b = 0; b < n; ++b) {
      const float* r = io.bands[b] + x0;
      for (int x = 0; x < len; ++x) {
        float v = r[x];
        const bool finite =
            (v >= -FLT_MAX) & (v <= FLT_MAX);  // false for NaN and ±Inf; & not && keeps it branch-free
        const bool positive = v > 0.0f;
        bad[x] |= static_cast<uint8_t>((finite ? 0 : spectral::kQualityNonFinite) |
                                       (finite & !positive ? spectral::kQualityNonPositive : 0));
        v = v > kLo ? v : kLo;  // also maps NaN to kLo
        v = v < kHi ? v : kHi;
        L[x] = fastLog2(v);
      }
      for (int j = 0; j < m; ++j) {
        const float t = k.t_log2[static_cast<size_t>(j * n + b)];
        float* yj = y + static_cast<size_t>(j) * kBlock;
        for (int x = 0; x < len; ++x) yj[x] += t * L[x];
      }
    }
    for (int x = 0; x < len; ++x) c1u[x] = c2u[x] = s1[x] = s2[x] = yy[x] = 0.0f;
    for (int j = 0; j < m; ++j) {
      const float p1 = k.p1[static_cast<size_t>(j)], p2 = k.p2[static_cast<size_t>(j)];
      const float m1 = k.m1[static_cast<size_t>(j)], m2 = k.m2[static_cast<size_t>(j)];
      const float* yj = y + static_cast<size_t>(j) * kBlock;
      for (int x = 0; x < len; ++x) {
        const float v = yj[x];
        c1u[x] += p1 * v;
        c2u[x] += p2 * v;
        s1[x] += m1 * v;
        s2[x] += m2 * v;
        yy[x] += v * v;
      }
    }
    const uint8_t* __restrict qin = io.quality_in + x0;
    float* __restrict out_sto2 = io.sto2 + x0;
    float* __restrict out_thb = io.thb + x0;
    float* __restrict out_res = io.residual + x0;
    uint8_t* __restrict out_q = io.quality_out + x0;
    // Locals, not k.*: the float stores below could otherwise alias the kernel's float members.
    const float inv_m1_sq = k.inv_m1_sq, inv_m2_sq = k.inv_m2_sq, min_thb = k.min_thb;
    for (int x = 0; x < len; ++x) {
      // Exact 2-variable NNLS (see OximetryModel::solve): unconstrained if both ≥ 0, else the better axis.
      const float a1 = std::max(s1[x], 0.0f) * inv_m1_sq;
      const float a2 = std::max(s2[x], 0.0f) * inv_m2_sq;
      const float rr1 = yy[x] - a1 * s1[x];
      const float rr2 = yy[x] - a2 * s2[x];
      const float rrf = yy[x] - (c1u[x] * s1[x] + c2u[x] * s2[x]);
      const bool both = (c1u[x] >= 0.0f) & (c2u[x] >= 0.0f);
      const bool use1 = rr1 <= rr2;
      const float c1 = both ? c1u[x] : (use1 ? a1 : 0.0f);
      const float c2 = both ? c2u[x] : (use1 ? 0.0f : a2);
      const float rr = both ? rrf : (use1 ? rr1 : rr2);
      const float thb = c1 + c2;
      // Flags in 32-bit ints so every condition in the loop has the width of a float (GCC vectorises mixed
      // 8-bit/32-bit masks poorly).
      int32_t q = static_cast<int32_t>(qin[x]) | static_cast<int32_t>(bad[x]);
      const int32_t fit_bad = thb > min_thb ? 0 : spectral::kQualityFitInvalid;
      q |= q == 0 ? fit_bad : 0;
      const bool valid = q == 0;
      out_sto2[x] = valid ? c1 / thb : nan;
      out_thb[x] = valid ? thb * 1e6f : nan;  // M·cm → µM·cm
      out_res[x] = valid ? std::sqrt(std::max(rr, 0.0f) / yy[x]) : nan;
      out_q[x] = static_cast<uint8_t>(q);
    }
  }
}

// The same computation with the band and row counts known at compile time (the default 5-band set and other
// small sets): all per-pixel values stay in registers, no scratch arrays.
template <int N, int M>
MVHSI_OXI_CLONES void processRowFixed(const OximetryModel::Kernel& k, const RowIo& io, int width) {
  constexpr float kLo = 1e-4f, kHi = 2.0f;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  float T[M][N], P1[M], P2[M], M1[M], M2[M];
  for (int j = 0; j < M; ++j) {
    for (int b = 0; b < N; ++b) T[j][b] = k.t_log2[static_cast<size_t>(j * N + b)];
    P1[j] = k.p1[static_cast<size_t>(j)];
    P2[j] = k.p2[static_cast<size_t>(j)];
    M1[j] = k.m1[static_cast<size_t>(j)];
    M2[j] = k.m2[static_cast<size_t>(j)];
  }
  const float inv_m1_sq = k.inv_m1_sq, inv_m2_sq = k.inv_m2_sq, min_thb = k.min_thb;
  // Flags go to an int32 block buffer first: a uint8_t store inside the pixel loop may alias anything (char
  // type), which would make the compiler reload the band pointers and give up vectorising.
  alignas(64) int32_t qblock[kBlock];
  for (int x0 = 0; x0 < width; x0 += kBlock) {
    const int len = std::min(kBlock, width - x0);
    const uint8_t* __restrict qin = io.quality_in + x0;
    float* __restrict out_sto2 = io.sto2 + x0;
    float* __restrict out_thb = io.thb + x0;
    float* __restrict out_res = io.residual + x0;
    // The block's band values in one local array: with N known, r[b][x] is then plain addressing (an array of
    // band pointers would be reloaded every pixel).
    alignas(64) float r[N][kBlock];
    for (int b = 0; b < N; ++b) std::memcpy(r[b], io.bands[b] + x0, static_cast<size_t>(len) * sizeof(float));
    for (int x = 0; x < len; ++x) {
      int32_t bad = 0;
      float y[M] = {};
#pragma GCC unroll 16
      for (int b = 0; b < N; ++b) {
        float v = r[b][x];
        const bool finite = (v >= -FLT_MAX) & (v <= FLT_MAX);
        const bool positive = v > 0.0f;
        bad |= (finite ? 0 : spectral::kQualityNonFinite) |
               (finite & !positive ? spectral::kQualityNonPositive : 0);
        v = v > kLo ? v : kLo;
        v = v < kHi ? v : kHi;
        const float L = fastLog2(v);
#pragma GCC unroll 16
        for (int j = 0; j < M; ++j) y[j] += T[j][b] * L;
      }
      float c1u = 0.0f, c2u = 0.0f, s1 = 0.0f, s2 = 0.0f, yy = 0.0f;
#pragma GCC unroll 16
      for (int j = 0; j < M; ++j) {
        c1u += P1[j] * y[j];
        c2u += P2[j] * y[j];
        s1 += M1[j] * y[j];
        s2 += M2[j] * y[j];
        yy += y[j] * y[j];
      }
      const float a1 = std::max(s1, 0.0f) * inv_m1_sq;
      const float a2 = std::max(s2, 0.0f) * inv_m2_sq;
      const float rr1 = yy - a1 * s1, rr2 = yy - a2 * s2, rrf = yy - (c1u * s1 + c2u * s2);
      const bool both = (c1u >= 0.0f) & (c2u >= 0.0f);
      const bool use1 = rr1 <= rr2;
      const float c1 = both ? c1u : (use1 ? a1 : 0.0f);
      const float c2 = both ? c2u : (use1 ? 0.0f : a2);
      const float rr = both ? rrf : (use1 ? rr1 : rr2);
      const float thb = c1 + c2;
      int32_t q = static_cast<int32_t>(qin[x]) | bad;
      q |= q == 0 ? (thb > min_thb ? 0 : spectral::kQualityFitInvalid) : 0;
      const bool valid = q == 0;
      out_sto2[x] = valid ? c1 / thb : nan;
      out_thb[x] = valid ? thb * 1e6f : nan;
      out_res[x] = valid ? std::sqrt(std::max(rr, 0.0f) / yy) : nan;
      qblock[x] = q;
    }
    uint8_t* out_q = io.quality_out + x0;
    for (int x = 0; x < len; ++x) out_q[x] = static_cast<uint8_t>(qblock[x]);
  }
}

using RowFn = void (*)(const OximetryModel::Kernel&, const RowIo&, int);

// Compile-time kernels for the band sets people use: 5 bands (3 rows), 6 (4), 7 (5); others use processRow.
RowFn fixedKernelFor(int n, int m) {
  if (n == 5 && m == 3) return &processRowFixed<5, 3>;
  if (n == 6 && m == 4) return &processRowFixed<6, 4>;
  if (n == 7 && m == 5) return &processRowFixed<7, 5>;
  return nullptr;
}

}  // namespace

StatusOr<OximetryMaps> computeOximetry(const spectral::SpectralCube& cube, const cv::Mat& quality_in,
                                       const OximetryModel& model) {
  OximetryMaps maps;
  MVHSI_RETURN_IF_ERROR(computeOximetryInto(cube, quality_in, model, maps));
  return maps;
}

Status computeOximetryInto(const spectral::SpectralCube& cube, const cv::Mat& quality_in,
                           const OximetryModel& model, OximetryMaps& maps) {
  const auto& idx = model.cubeBandIndices();
  for (size_t i = 0; i < idx.size(); ++i) {
    if (idx[i] >= cube.bandCount()) {
      return absl::InvalidArgumentError(fmt::format(
          "oximetry: the model uses band {} but the cube has {} bands", idx[i], cube.bandCount()));
    }
    const double got = cube.band(idx[i]).wavelength_nm, want = model.wavelengthsNm()[i];
    if (std::abs(got - want) > 0.5) {
      return absl::InvalidArgumentError(fmt::format(
          "oximetry: model band {} is {} nm but cube band {} is {} nm (model built for another cube)", i,
          want, idx[i], got));
    }
  }
  if (!quality_in.empty() && (quality_in.type() != CV_8UC1 || quality_in.size() != cube.size())) {
    return absl::InvalidArgumentError("oximetry: quality mask must be CV_8UC1 of the cube's size");
  }
  std::vector<cv::Mat> planes;
  for (int i : idx) {
    cv::Mat p = cube.plane(i);
    if (p.depth() != CV_32F) p.convertTo(p, CV_32F);
    planes.push_back(p);
  }
  const cv::Size size = cube.size();
  maps.sto2.create(size, CV_32FC1);
  maps.thb.create(size, CV_32FC1);
  maps.residual.create(size, CV_32FC1);
  maps.quality.create(size, CV_8UC1);
  const OximetryModel::Kernel& k = model.kernel();
  const RowFn fixed = fixedKernelFor(k.n, k.m);
  const int rows = size.height;
  // Stripes of ~16 rows: enough of them to balance the cores, few enough to make scheduling negligible.
  cv::parallel_for_(
      cv::Range(0, rows),
      [&](const cv::Range& range) {
        std::vector<float> scratch(static_cast<size_t>(k.m) * kBlock);
        const std::vector<uint8_t> zeros(static_cast<size_t>(size.width), 0);
        std::vector<const float*> band_rows(static_cast<size_t>(k.n));
        for (int r = range.start; r < range.end; ++r) {
          for (int b = 0; b < k.n; ++b)
            band_rows[static_cast<size_t>(b)] = planes[static_cast<size_t>(b)].ptr<float>(r);
          RowIo io{band_rows.data(),
                   quality_in.empty() ? zeros.data() : quality_in.ptr<uint8_t>(r),
                   maps.sto2.ptr<float>(r),
                   maps.thb.ptr<float>(r),
                   maps.residual.ptr<float>(r),
                   maps.quality.ptr<uint8_t>(r)};
          if (fixed) {
            fixed(k, io, size.width);
          } else {
            processRow(k, io, size.width, scratch.data());
          }
        }
      },
      std::max(1.0, rows / 16.0));
  return OkStatus();
}

}  // namespace mvhsi::oximetry
