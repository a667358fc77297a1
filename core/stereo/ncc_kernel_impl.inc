// SPDX-License-Identifier: Apache-2.0
// The NCC kernels, included by ncc_kernel_{generic,avx2,avx512}.cpp after defining
//   NCC_VL  lanes per float vector (4, 8, 16)   and   NCC_FN  the name of the exported table function.
// Everything here has internal linkage and uses no std templates: an inline function compiled with AVX-512
// flags must never be picked by the linker for code that runs on an older CPU.
//
// Cost pass, per image row and column tile, for every left column x' entering the window and every
// disparity index j (contiguous):
//   col[x'][j] += L(y+r, x')·R(y+r, x'−d) − L(y−r−1, x')·R(y−r−1, x'−d)      vertical running sum
//   box[j]     += col[x'][j] − col[x'−2r−1][j]                                horizontal running sum
// and for the centre c = x' − r the zero-mean NCC
//   ncc = (box − n·μL·μR) / (n·σL·σR) = (box − a·μR) · (b·s)
// is reduced to its best index for the left pixel and, along the diagonal, for every right pixel (the
// right-image best disparities for the cross-check come from this same pass). The window size only enters
// through the two subtractions, so the cost per pixel and disparity is independent of it. Column tiles keep
// the col state (tile + 2r columns × disparities) in L2 instead of streaming a whole row's worth.

namespace mvhsi::stereo::detail {
namespace {

// The inner loops are built from small helpers and lambdas; GCC's -O2 heuristics sometimes leave one out of
// line (a call per vector, state spilled to memory), so they are forced inline.
#define NCC_INLINE inline __attribute__((always_inline))

typedef float VF __attribute__((vector_size(NCC_VL * 4)));
typedef std::int32_t VI __attribute__((vector_size(NCC_VL * 4)));
typedef double VD __attribute__((vector_size(NCC_VL * 4)));  // NCC_VL / 2 doubles
typedef float VFH __attribute__((vector_size(NCC_VL * 2)));  // NCC_VL / 2 floats
constexpr int kHalf = NCC_VL / 2;

NCC_INLINE VF loadF(const float* p) {
  VF v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
NCC_INLINE void storeF(float* p, VF v) { __builtin_memcpy(p, &v, sizeof v); }
NCC_INLINE VD loadD(const double* p) {
  VD v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
NCC_INLINE void storeD(double* p, VD v) { __builtin_memcpy(p, &v, sizeof v); }
NCC_INLINE VD loadFH(const float* p) {
  VFH v;
  __builtin_memcpy(&v, p, sizeof v);
  return __builtin_convertvector(v, VD);
}
NCC_INLINE void storeFH(float* p, VD v) {
  const VFH f = __builtin_convertvector(v, VFH);
  __builtin_memcpy(p, &f, sizeof f);
}
NCC_INLINE VD vsqrt(VD v) {
#if NCC_VL == 16
  return _mm512_mask_sqrt_pd(v, 0xFF, v);  // (the unmasked form trips GCC 12's -Wmaybe-uninitialized)
#elif NCC_VL == 8
  return _mm256_sqrt_pd(v);
#else
  return _mm_sqrt_pd(v);
#endif
}
NCC_INLINE VF splatF(float s) { return VF{} + s; }
NCC_INLINE VI splatI(std::int32_t s) { return VI{} + s; }
NCC_INLINE VI iota() {
  VI v{};
  for (int i = 0; i < NCC_VL; ++i) v[i] = i;
  return v;
}
// max(a, b) = a > b ? a : b, so NaN in `a` never wins (the x86 MAXPS rule, one instruction).
NCC_INLINE VF vmax(VF a, VF b) {
#if NCC_VL == 16
  return _mm512_mask_max_ps(a, 0xFFFF, a, b);  // (the unmasked form trips GCC 12's -Wuninitialized)
#elif NCC_VL == 8
  return _mm256_max_ps(a, b);
#else
  return _mm_max_ps(a, b);
#endif
}
NCC_INLINE VF vmin(VF a, VF b) { return a < b ? a : b; }

// Horizontal maximum by halving (log2(lanes) shuffles).
NCC_INLINE float hmax(VF v) {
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

// Natural log for positive normal floats (Cephes' logf polynomial, ~1 ulp); other lanes are garbage.
NCC_INLINE VF vlog(VF x) {
  const VI bits = (VI)x;
  VI e = ((bits >> 23) & 0xff) - 126;
  VF m = (VF)((bits & 0x007fffff) | 0x3f000000);  // mantissa in [0.5, 1)
  const VI small = m < 0.70710678f;
  e = e + small;  // small is −1 where true
  m = (small ? m + m : m) - 1.0f;
  const VF z = m * m;
  VF p = splatF(7.0376836292e-2f);
  p = p * m - 1.1514610310e-1f;
  p = p * m + 1.1676998740e-1f;
  p = p * m - 1.2420140846e-1f;
  p = p * m + 1.4249322787e-1f;
  p = p * m - 1.6668057665e-1f;
  p = p * m + 2.0000714765e-1f;
  p = p * m - 2.4999993993e-1f;
  p = p * m + 3.3333331174e-1f;
  const VF ef = __builtin_convertvector(e, VF);
  VF y = p * m * z;
  y += -2.12194440e-4f * ef;
  y += -0.5f * z;
  return m + y + 0.693359375f * ef;
}

// Score of index j at the current centre, scalar (for the neighbours of the peak).
NCC_INLINE float scoreAt(const float* box, const float* mu, const float* s, const float* pen, float a,
                         float b, int j) {
  return (box[j] - a * mu[j]) * (b * s[j]) + pen[j];
}

NCC_INLINE std::int32_t bitsOf(float f) {
  std::int32_t i;
  __builtin_memcpy(&i, &f, sizeof i);
  return i;
}

// The argmax runs on scores whose lowest mantissa bits are replaced by the disparity index, so a plain
// max finds value and index at once (one instruction instead of compare + two blends). This perturbs the
// compared score by < 2^(index_bits − 23) relative, a tie at that level; reported scores are recomputed.
inline int indexBits(int padded_disp) {
  int bits = 0;
  while ((1 << bits) < padded_disp) ++bits;
  return bits;
}

// --- window statistics -------------------------------------------------------------------------------

// sum += sign·row, sq += sign·row² over n entries (double accumulators).
inline void accumulate(double* sum, double* sq, const float* row, int n, double sign) {
  int x = 0;
  for (; x + kHalf <= n; x += kHalf) {
    const VD v = loadFH(row + x);
    storeD(sum + x, loadD(sum + x) + sign * v);
    storeD(sq + x, loadD(sq + x) + sign * v * v);
  }
  for (; x < n; ++x) {
    const double v = row[x];
    sum[x] += sign * v;
    sq[x] += sign * v * v;
  }
}

// Window sums over [c − r, c + r] of the column sums, for c ∈ [lo, hi), vectorised over c.
template <typename F>
inline void windows(const double* sum, const double* sq, int r, int lo, int hi, F&& emit) {
  int c = lo;
  for (; c + kHalf <= hi; c += kHalf) {
    VD s{}, q{};
    for (int k = -r; k <= r; ++k) {
      s += loadD(sum + c + k);
      q += loadD(sq + c + k);
    }
    emit(c, s, q);
  }
  for (; c < hi; ++c) {  // tail: one lane at a time, padded with zeros
    VD s{}, q{};
    for (int k = -r; k <= r; ++k) {
      s[0] += sum[c + k];
      q[0] += sq[c + k];
    }
    emit(c, s, q, 1);
  }
}

void stats(const NccKernelArgs& g, const NccStatsState& st, int y, bool first, const NccRowStats& out) {
  const int W = g.width, r = g.radius, Dp = g.padded_disp, Wq = W + Dp;
  const double n = static_cast<double>(2 * r + 1) * (2 * r + 1);
  if (first) {
    for (int x = 0; x < W; ++x) st.l_sum[x] = st.l_sq[x] = 0.0;
    for (int q = 0; q < Wq; ++q) st.q_sum[q] = st.q_sq[q] = 0.0;
    for (int k = 0; k <= 2 * r; ++k) {
      accumulate(st.l_sum, st.l_sq, g.left_rows[y + k], W, 1.0);
      accumulate(st.q_sum, st.q_sq, g.right_q_rows[y + k], Wq, 1.0);
    }
  } else {
    accumulate(st.l_sum, st.l_sq, g.left_rows[y + 2 * r], W, 1.0);
    accumulate(st.l_sum, st.l_sq, g.left_rows[y - 1], W, -1.0);
    accumulate(st.q_sum, st.q_sq, g.right_q_rows[y + 2 * r], Wq, 1.0);
    accumulate(st.q_sum, st.q_sq, g.right_q_rows[y - 1], Wq, -1.0);
  }
  const double rel = st.min_rel_variance;
  const double inv_n = 1.0 / n;
  const auto moments = [&](VD s, VD q, VD& mean, VD& var, VD& inv_sd) {
    mean = s * inv_n;
    var = q * inv_n - mean * mean;
    var = var > 0.0 ? var : VD{};
    const auto textured = var > rel * (1.0 + mean * mean);
    const VD sd = vsqrt(n * var);
    inv_sd = textured ? 1.0 / sd : VD{};
    return textured;
  };
  // Left: centres whose window lies inside the image.
  for (int x = 0; x < W; ++x) out.a[x] = out.b[x] = out.var[x] = 0.0f;
  windows(st.l_sum, st.l_sq, r, r, W - r, [&](int c, VD s, VD q, int lanes = kHalf) {
    VD mean, var, inv_sd;
    moments(s, q, mean, var, inv_sd);
    if (lanes == kHalf) {
      storeFH(out.a + c, s);
      storeFH(out.b + c, inv_sd);
      storeFH(out.var + c, var);
    } else {
      out.a[c] = static_cast<float>(s[0]);
      out.b[c] = static_cast<float>(inv_sd[0]);
      out.var[c] = static_cast<float>(var[0]);
    }
  });
  // Right, flipped: right column xr = W − 1 − min_disp − q must have its window inside the image.
  for (int q = 0; q < Wq; ++q) {
    out.mu_q[q] = 0.0f;
    out.s_q[q] = __builtin_nanf("");
  }
  int q_lo = r - g.min_disp, q_hi = W - r - g.min_disp;  // [q_lo, q_hi)
  if (q_lo < r) q_lo = r;
  if (q_hi > Wq - r) q_hi = Wq - r;
  if (q_hi <= q_lo) return;
  const VD nan_d = VD{} + __builtin_nan("");
  windows(st.q_sum, st.q_sq, r, q_lo, q_hi, [&](int q, VD s, VD sq, int lanes = kHalf) {
    VD mean, var, inv_sd;
    const auto textured = moments(s, sq, mean, var, inv_sd);
    const VD sv = textured ? inv_sd : nan_d;
    if (lanes == kHalf) {
      storeFH(out.mu_q + q, mean);
      storeFH(out.s_q + q, sv);
    } else {
      out.mu_q[q] = static_cast<float>(mean[0]);
      out.s_q[q] = static_cast<float>(sv[0]);
    }
  });
}

// --- cost pass ---------------------------------------------------------------------------------------

struct RowCtx {
  const NccKernelArgs* g;
  const NccRowStats* st;
  const NccRowOutput* out;
  float* col;
  float* box;
  float* right_v;
  const float* l_new;
  const float* l_old;
  const float* q_new;
  const float* q_old;
  VI keep, lane;
  std::int32_t index_mask;
  int W, r, win, Dp, D_full, x0;
};

// Column xe: running update of its vertical sum (kUpdate; on a tile's first row the sums were just built),
// the horizontal window sum, and — kEvaluate — the NCC of the centre it completes.
template <bool kUpdate, bool kHasOld, bool kEvaluate>
NCC_INLINE void step(const RowCtx& k, int xe) {
  const NccKernelArgs& g = *k.g;
  const int Dp = k.Dp;
  float* col_e = k.col + static_cast<std::size_t>(xe - k.x0) * Dp;
  const float* col_x = kHasOld ? k.col + static_cast<std::size_t>(xe - k.win - k.x0) * Dp : nullptr;
  const int pe = k.W - 1 - xe;
  const VF ln = splatF(kUpdate ? k.l_new[xe] : 0.0f);
  const VF lo = splatF(kUpdate ? k.l_old[xe] : 0.0f);
  const float* qn = kUpdate ? k.q_new + pe : nullptr;
  const float* qo = kUpdate ? k.q_old + pe : nullptr;
  float* const box = k.box;
  const auto column = [&](int j) __attribute__((always_inline)) {
    if constexpr (kUpdate) {
      const VF cv = loadF(col_e + j) + ln * loadF(qn + j) - lo * loadF(qo + j);
      storeF(col_e + j, cv);
      return cv;
    } else {
      return loadF(col_e + j);
    }
  };
  if constexpr (!kEvaluate) {
    for (int j = 0; j < Dp; j += NCC_VL) {
      const VF cv = column(j);
      storeF(box + j, loadF(box + j) + cv - (kHasOld ? loadF(col_x + j) : VF{}));
    }
  } else {
    const int c = xe - k.r;
    const int p0 = k.W - 1 - c;
    const float* mu = k.st->mu_q + p0;
    const float* s = k.st->s_q + p0;
    const float ac = k.st->a[c], bc = k.st->b[c];
    const VF av = splatF(ac);
    const VF bv = splatF(bc);
    float* rv = k.right_v + p0;
    VF best = splatF(-__builtin_inff());
    const auto body = [&](int j, bool tail) __attribute__((always_inline)) {
      const VF cv = column(j);
      const VF bx = loadF(box + j) + cv - (kHasOld ? loadF(col_x + j) : VF{});
      storeF(box + j, bx);
      VF v = (bx - av * loadF(mu + j)) * (bv * loadF(s + j));
      if (tail) v += loadF(g.penalty + j);  // indices beyond the range never win
      const VF e = (VF)(((VI)v & k.keep) | (k.lane + j));
      best = vmax(e, best);
      // Right-image best along the diagonal x − d = const. (This load overlaps the previous centre's store
      // shifted by one float; merging into aligned blocks to keep store forwarding was measured and gave
      // nothing once the loop is fully inlined.)
      storeF(rv + j, vmax(e, loadF(rv + j)));
    };
    int j = 0;
    for (; j < k.D_full; j += NCC_VL) body(j, false);
    for (; j < Dp; j += NCC_VL) body(j, true);
    const float top = hmax(best);
    if (!(top > -__builtin_inff())) return;  // no candidate disparity
    const int bj = bitsOf(top) & k.index_mask;
    const NccRowOutput& out = *k.out;
    out.best_j[c] = bj;
    out.c0[c] = scoreAt(box, mu, s, g.penalty, ac, bc, bj);
    out.cm[c] = bj > 0 ? scoreAt(box, mu, s, g.penalty, ac, bc, bj - 1) : __builtin_nanf("");
    out.cp[c] = bj + 1 < Dp ? scoreAt(box, mu, s, g.penalty, ac, bc, bj + 1) : __builtin_nanf("");
    if (g.want_second) {
      VF sec = splatF(-__builtin_inff());
      const VI lo_i = splatI(bj - 1);
      const VI hi_i = splatI(bj + 1);
      for (int jj = 0; jj < Dp; jj += NCC_VL) {
        const VF v = (loadF(box + jj) - av * loadF(mu + jj)) * (bv * loadF(s + jj)) + loadF(g.penalty + jj);
        const VI jv = k.lane + jj;
        sec = ((jv < lo_i) | (jv > hi_i)) ? vmax(v, sec) : sec;
      }
      out.c2[c] = hmax(sec);
    }
  }
}

template <bool kUpdate>
void sweep(const RowCtx& k, int xa, int xb) {
  const int split = k.x0 + k.win;  // columns before this have no column leaving the window
  const float* b = k.st->b;
  for (int xe = k.x0; xe < xb + k.r; ++xe) {
    const int c = xe - k.r;
    const bool eval = c >= xa && b[c] != 0.0f;  // b = 0: textureless, NCC undefined
    if (xe < split) {
      eval ? step<kUpdate, false, true>(k, xe) : step<kUpdate, false, false>(k, xe);
    } else {
      eval ? step<kUpdate, true, true>(k, xe) : step<kUpdate, true, false>(k, xe);
    }
  }
}

void row(const NccKernelArgs& g, const NccScratch& sc, int y, bool first, int xa, int xb,
         const NccRowStats& st, float* right_v, const NccRowOutput& out) {
  RowCtx k;
  k.g = &g;
  k.st = &st;
  k.out = &out;
  k.col = sc.col;
  k.box = sc.box;
  k.right_v = right_v;
  k.W = g.width;
  k.r = g.radius;
  k.win = 2 * g.radius + 1;
  k.Dp = g.padded_disp;
  k.D_full = g.num_disp / NCC_VL * NCC_VL;
  k.x0 = xa - g.radius;  // first column of the tile's col state
  k.index_mask = (1 << indexBits(k.Dp)) - 1;
  k.keep = splatI(~k.index_mask);
  k.lane = iota();
  k.l_new = g.left_rows[y + 2 * k.r];
  k.l_old = first ? nullptr : g.left_rows[y - 1];
  k.q_new = g.right_q_rows[y + 2 * k.r];
  k.q_old = first ? nullptr : g.right_q_rows[y - 1];

  for (int j = 0; j < k.Dp; ++j) sc.box[j] = 0.0f;
  if (first) {  // the tile's first row: vertical sums from scratch
    for (int xe = k.x0; xe < xb + k.r; ++xe) {
      float* col_e = sc.col + static_cast<std::size_t>(xe - k.x0) * k.Dp;
      for (int j = 0; j < k.Dp; j += NCC_VL) storeF(col_e + j, VF{});
      for (int t = 0; t < k.win; ++t) {
        const VF ls = splatF(g.left_rows[y + t][xe]);
        const float* q = g.right_q_rows[y + t] + (k.W - 1 - xe);
        for (int j = 0; j < k.Dp; j += NCC_VL) storeF(col_e + j, loadF(col_e + j) + ls * loadF(q + j));
      }
    }
    sweep<false>(k, xa, xb);
  } else {
    sweep<true>(k, xa, xb);
  }
}

void rightBest(const NccKernelArgs& g, const float* right_v, std::int32_t* out) {
  const int W = g.width, Wq = W + g.padded_disp;
  const std::int32_t index_mask = (1 << indexBits(g.padded_disp)) - 1;
  for (int xr = 0; xr < W; ++xr) {
    const long q = static_cast<long>(W) - 1 - g.min_disp - xr;
    const float v = (q >= 0 && q < Wq) ? right_v[q] : -__builtin_inff();
    out[xr] = v > -__builtin_inff() ? (bitsOf(v) & index_mask) : -1;
  }
}

// --- sub-pixel ---------------------------------------------------------------------------------------

NCC_INLINE VF clampHalf(VF d) { return vmin(vmax(d, splatF(-0.5f)), splatF(0.5f)); }

void subpixel(const float* cm, const float* c0, const float* cp, int n, int fit, float* delta) {
  for (int i = 0; i < n; i += NCC_VL) {
    VF m, z, p;
    if (i + NCC_VL <= n) {
      m = loadF(cm + i), z = loadF(c0 + i), p = loadF(cp + i);
    } else {  // tail: unused lanes get a non-peak
      m = z = p = splatF(0.0f);
      for (int k = 0; i + k < n; ++k) m[k] = cm[i + k], z[k] = c0[i + k], p[k] = cp[i + k];
    }
    const VI peak = (z >= m) & (z >= p);  // false for NaN
    const VF den = m + p - 2.0f * z;
    const VF parabola = (den < 0.0f) ? clampHalf((m - p) / (2.0f * den)) : VF{};
    VF d;
    if (fit == 2) {
      const VF slope = z - vmin(m, p);
      d = (slope > 0.0f) ? clampHalf((p - m) / (2.0f * slope)) : VF{};
    } else if (fit == 1) {
      d = parabola;
    } else {
      // Gaussian: parabola through log NCC. With a = ln(c0/cm), b = ln(c0/cp) ≥ 0, δ = (a − b)/(2(a + b)).
      const VI positive = (m > 0.0f) & (p > 0.0f);
      const VF a = vlog(z / (positive ? m : splatF(1.0f)));
      const VF b = vlog(z / (positive ? p : splatF(1.0f)));
      const VF sum = a + b;
      const VI ok = positive & (sum > 0.0f);
      d = ok ? clampHalf((a - b) / (2.0f * (ok ? sum : splatF(1.0f)))) : parabola;
    }
    d = peak ? d : VF{};
    if (i + NCC_VL <= n) {
      storeF(delta + i, d);
    } else {
      for (int k = 0; i + k < n; ++k) delta[i + k] = d[k];
    }
  }
}

}  // namespace

#undef NCC_INLINE

NccKernels NCC_FN() { return NccKernels{&stats, &row, &subpixel, &rightBest}; }

}  // namespace mvhsi::stereo::detail
