// SPDX-License-Identifier: Apache-2.0
// Internal to mvhsi_stereo: the NCC cost/argmax kernel, compiled once per instruction set (ncc_kernel_*.cpp)
// and chosen at run time, so the default build runs on any x86-64 and uses AVX2/AVX-512 where present.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mvhsi::stereo::detail {

// Everything is float, rows contiguous. Row pointers are "padded": entry k is image row k − radius
// (reflected at the top/bottom), so the window of image row y spans entries y … y + 2·radius.
// Disparity index j ∈ [0, padded_disp) means d = min_disp + j. Right-image quantities are stored flipped:
// index q = width − 1 − x + j for left column x, i.e. right column xr = width − 1 − min_disp − q, which makes
// them contiguous in j for a fixed left pixel; flipped rows have width + padded_disp entries.
struct NccKernelArgs {
  int width = 0, height = 0, radius = 0;
  int min_disp = 0, num_disp = 0, padded_disp = 0;  // padded_disp: num_disp rounded up to 16
  const float* const* left_rows = nullptr;          // height + 2·radius pointers, width floats each
  const float* const* right_q_rows = nullptr;       // height + 2·radius pointers, flipped, 0 outside the image
  const float* penalty = nullptr;                   // padded_disp entries: 0 for j < num_disp, NaN beyond
  bool want_second = false;                         // also find the best score outside j−1…j+1
};

// Window statistics of the current row (computed by the caller).
struct NccRowStats {
  const float* a = nullptr;     // width: n·mean of the left window
  const float* b = nullptr;     // width: 1/(√n·σ) of the left window; 0 ⇒ textureless, not evaluated
  const float* mu_q = nullptr;  // width + padded_disp, flipped: mean of the right window
  const float* s_q = nullptr;   // width + padded_disp, flipped: 1/(√n·σ); NaN ⇒ unusable right window
};

// Results of the current row, `width` entries each: best index (−1: none), NCC at j, j−1, j+1 (NaN when
// unavailable), best outside j−1…j+1 (−inf when none or not wanted); right_best_j: best index per right
// column (−1: none).
struct NccRowOutput {
  std::int32_t* best_j = nullptr;
  float* c0 = nullptr;
  float* cm = nullptr;
  float* cp = nullptr;
  float* c2 = nullptr;
  std::int32_t* right_best_j = nullptr;
};

// Per-stripe state, allocated by the caller (keeps the ISA-specific files free of std templates).
struct NccScratch {
  float* col = nullptr;             // width × padded_disp: vertical window sums of L·R per column
  float* box = nullptr;             // padded_disp: window sums for the current centre
  float* right_v = nullptr;         // width + padded_disp: best (score, index) per right pixel (flipped)
};

// Processes image row y. `first` restarts the vertical running sums (the first row of a stripe); later rows
// must follow in order. Stripes run in parallel, and restarting bounds the float drift of the sums.
using NccRowFn = void (*)(const NccKernelArgs& args, const NccScratch& scratch, int y, bool first,
                          const NccRowStats& stats, const NccRowOutput& out);

void nccRowGeneric(const NccKernelArgs&, const NccScratch&, int, bool, const NccRowStats&, const NccRowOutput&);
void nccRowAvx2(const NccKernelArgs&, const NccScratch&, int, bool, const NccRowStats&, const NccRowOutput&);
void nccRowAvx512(const NccKernelArgs&, const NccScratch&, int, bool, const NccRowStats&, const NccRowOutput&);

enum class NccIsa { kGeneric, kAvx2, kAvx512 };
// The best kernel this CPU runs, and whether a given one is runnable here.
NccIsa bestNccIsa();
bool nccIsaSupported(NccIsa isa);
NccRowFn nccRowFn(NccIsa isa);
const char* nccIsaName(NccIsa isa);

}  // namespace mvhsi::stereo::detail
