// SPDX-License-Identifier: Apache-2.0
// The NCC stripe kernel, included by ncc_kernel_{generic,avx2,avx512}.cpp after defining
//   NCC_VL  lanes per vector (4, 8, 16)   and   NCC_FN  the exported function name.
// Everything here has internal linkage and uses no std templates: an inline function compiled with AVX-512
// flags must never be picked by the linker for code that runs on an older CPU.
//
// Per image row, for every left column x' entering the window and every disparity index j (contiguous):
//   col[x'][j] += L(y+r, x')·R(y+r, x'−d) − L(y−r−1, x')·R(y−r−1, x'−d)      vertical running sum
//   box[j]     += col[x'][j] − col[x'−2r−1][j]                                horizontal running sum
// and for the centre c = x' − r the zero-mean NCC
//   ncc = (box − n·μL·μR) / (n·σL·σR) = (box − a·μR) · (b·s)
// is reduced to its best index for the left pixel and, along the diagonal, for every right pixel (the
// right-image best disparities for the cross-check come from this same pass). The window size only enters
// through the two subtractions, so the cost per pixel and disparity is independent of it.

namespace mvhsi::stereo::detail {
namespace {

typedef float VF __attribute__((vector_size(NCC_VL * 4)));
typedef std::int32_t VI __attribute__((vector_size(NCC_VL * 4)));

inline VF loadF(const float* p) {
  VF v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
inline VI loadI(const std::int32_t* p) {
  VI v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
inline void storeF(float* p, VF v) { __builtin_memcpy(p, &v, sizeof v); }
inline void storeI(std::int32_t* p, VI v) { __builtin_memcpy(p, &v, sizeof v); }
inline VF splatF(float s) { return VF{} + s; }
inline VI splatI(std::int32_t s) { return VI{} + s; }
inline VI iota() {
  VI v{};
  for (int i = 0; i < NCC_VL; ++i) v[i] = i;
  return v;
}
inline VF vmax(VF a, VF b) { return a > b ? a : b; }  // NaN in `a` never wins

// Horizontal maximum by halving (log2(lanes) shuffles).
inline float hmax(VF v) {
#if NCC_VL == 16
  v = vmax(v, __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7));
  v = vmax(v, __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11));
  v = vmax(v, __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13));
  v = vmax(v, __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14));
#elif NCC_VL == 8
  v = vmax(v, __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3));
  v = vmax(v, __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5));
  v = vmax(v, __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6));
#elif NCC_VL == 4
  v = vmax(v, __builtin_shufflevector(v, v, 2, 3, 0, 1));
  v = vmax(v, __builtin_shufflevector(v, v, 1, 0, 3, 2));
#else
#error "NCC_VL must be 4, 8 or 16"
#endif
  return v[0];
}

// Score of index j at the current centre, scalar (for the neighbours of the peak).
inline float scoreAt(const float* box, const float* mu, const float* s, const float* pen, float a, float b,
                     int j) {
  return (box[j] - a * mu[j]) * (b * s[j]) + pen[j];
}

inline std::int32_t bitsOf(float f) {
  std::int32_t i;
  __builtin_memcpy(&i, &f, sizeof i);
  return i;
}

void row(const NccKernelArgs& g, const NccScratch& sc, int y, bool first, const NccRowStats& st,
         const NccRowOutput& out) {
  const int W = g.width;
  const int r = g.radius;
  const int win = 2 * r + 1;
  const int Dp = g.padded_disp;
  const int D = g.num_disp;
  const int Wq = W + Dp;
  // The argmax runs on scores whose lowest mantissa bits are replaced by the disparity index, so a plain
  // max finds value and index at once (one instruction instead of compare + two blends). This perturbs the
  // compared score by < 2^(index_bits − 23) relative, a tie at that level; the reported scores are
  // recomputed exactly.
  int index_bits = 0;
  while ((1 << index_bits) < Dp) ++index_bits;
  const std::int32_t index_mask = (1 << index_bits) - 1;
  const VI keep = splatI(~index_mask);
  const VI lane = iota();
  float* const col = sc.col;
  float* const box = sc.box;
  const float* l_new = g.left_rows[y + 2 * r];
  const float* l_old = first ? nullptr : g.left_rows[y - 1];
  const float* q_new = g.right_q_rows[y + 2 * r];
  const float* q_old = first ? nullptr : g.right_q_rows[y - 1];

  for (int p = 0; p < Wq; ++p) sc.right_v[p] = -__builtin_inff();
  for (int j = 0; j < Dp; ++j) box[j] = 0.0f;
  for (int x = 0; x < W; ++x) {
    out.best_j[x] = -1;
    out.c0[x] = out.cm[x] = out.cp[x] = __builtin_nanf("");
    out.c2[x] = -__builtin_inff();
  }

  for (int xe = 0; xe < W; ++xe) {
    float* col_e = col + static_cast<std::size_t>(xe) * Dp;
    const int pe = W - 1 - xe;
    const bool has_old = xe > 2 * r;
    const float* col_x = has_old ? col + static_cast<std::size_t>(xe - win) * Dp : nullptr;
    const int c = xe - r;  // centre whose window column xe completes
    const bool evaluate = c >= r && c < W - r && st.b[c] != 0.0f;  // b = 0: textureless, NCC undefined
    if (first) {  // vertical sums of column xe from scratch on a stripe's first row
      for (int j = 0; j < Dp; j += NCC_VL) storeF(col_e + j, VF{});
      for (int k = 0; k < win; ++k) {
        const VF ls = splatF(g.left_rows[y + k][xe]);
        const float* q = g.right_q_rows[y + k] + pe;
        for (int j = 0; j < Dp; j += NCC_VL) storeF(col_e + j, loadF(col_e + j) + ls * loadF(q + j));
      }
    }
    const VF ln = splatF(first ? 0.0f : l_new[xe]);
    const VF lo = splatF(first ? 0.0f : l_old[xe]);
    const float* qn = first ? col_e : q_new + pe;  // (unused on the first row: weights are 0)
    const float* qo = first ? col_e : q_old + pe;
    const int p0 = W - 1 - c;
    const float* mu = evaluate ? st.mu_q + p0 : nullptr;
    const float* s = evaluate ? st.s_q + p0 : nullptr;
    float* rv = sc.right_v + p0;
    const VF av = splatF(evaluate ? st.a[c] : 0.0f);
    const VF bv = splatF(evaluate ? st.b[c] : 0.0f);
    VF best = splatF(-__builtin_inff());
    for (int j = 0; j < Dp; j += NCC_VL) {
      // Running update of the column sum and of the horizontal window sum, then the NCC.
      const VF cv = loadF(col_e + j) + ln * loadF(qn + j) - lo * loadF(qo + j);
      storeF(col_e + j, cv);
      const VF bx = loadF(box + j) + cv - (has_old ? loadF(col_x + j) : VF{});
      storeF(box + j, bx);
      if (!evaluate) continue;
      VF v = (bx - av * loadF(mu + j)) * (bv * loadF(s + j));
      if (j + NCC_VL > D) v += loadF(g.penalty + j);  // indices beyond the range never win
      const VF e = (VF)(((VI)v & keep) | (lane + j));
      best = vmax(e, best);
      storeF(rv + j, vmax(e, loadF(rv + j)));
    }
    if (!evaluate) continue;
    const float top = hmax(best);
    if (!(top > -__builtin_inff())) continue;  // no candidate disparity
    const int bj = bitsOf(top) & index_mask;
    const float ac = st.a[c], bc = st.b[c];
    out.best_j[c] = bj;
    out.c0[c] = scoreAt(box, mu, s, g.penalty, ac, bc, bj);
    out.cm[c] = bj > 0 ? scoreAt(box, mu, s, g.penalty, ac, bc, bj - 1) : __builtin_nanf("");
    out.cp[c] = bj + 1 < Dp ? scoreAt(box, mu, s, g.penalty, ac, bc, bj + 1) : __builtin_nanf("");
    if (g.want_second) {
      VF sec = splatF(-__builtin_inff());
      const VI lo_i = splatI(bj - 1);
      const VI hi_i = splatI(bj + 1);
      for (int j = 0; j < Dp; j += NCC_VL) {
        const VF v = (loadF(box + j) - av * loadF(mu + j)) * (bv * loadF(s + j)) + loadF(g.penalty + j);
        const VI jv = lane + j;
        sec = ((jv < lo_i) | (jv > hi_i)) ? vmax(v, sec) : sec;
      }
      out.c2[c] = hmax(sec);
    }
  }
  // Right-image best index per right column xr (flipped index q = W − 1 − min_disp − xr).
  for (int xr = 0; xr < W; ++xr) {
    const long q = static_cast<long>(W) - 1 - g.min_disp - xr;
    const float v = (q >= 0 && q < Wq) ? sc.right_v[q] : -__builtin_inff();
    out.right_best_j[xr] = v > -__builtin_inff() ? (bitsOf(v) & index_mask) : -1;
  }
}

}  // namespace

void NCC_FN(const NccKernelArgs& args, const NccScratch& scratch, int y, bool first, const NccRowStats& stats,
            const NccRowOutput& out) {
  row(args, scratch, y, first, stats, out);
}

}  // namespace mvhsi::stereo::detail
