#include "nlinkrl/util/fixed_dense.hpp"

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_math.hpp"


namespace nlinkrl::fixed {
namespace {

// Four floats in one SSE register, eight in one AVX register (GCC and Clang vector
// extensions). Lane-wise + and * round each lane as the scalar operation does (no
// contraction: -ffp-contract=off), so a kernel vectorised over independent sums gives the bits
// of the scalar loop it replaces, at either width.
typedef float v4 __attribute__((vector_size(16)));
typedef float v8 __attribute__((vector_size(32)));
typedef float v16 __attribute__((vector_size(64)));
template <class V>
constexpr int kLanes = static_cast<int>(sizeof(V) / sizeof(float));

// Every kernel below is a template over the vector type, inlined into its entry point, so the
// SSE2 entry points, the AVX2 ones (compiled with target("avx2")) and the AVX-512 ones
// (target("avx512f"); the forward's tile is its own, pairing two outputs per register), chosen
// at run time, are the same sums at three widths. always_inline: a kernel left out of line
// would be compiled for the baseline whichever entry point called it.
#define NLINKRL_KERNEL [[gnu::always_inline]] inline
// GCC warns that a v8 or v16 argument would be passed differently with and without AVX; no
// kernel is ever called as a function (all are inlined), so no such call exists.
#pragma GCC diagnostic ignored "-Wpsabi"

template <class V>
NLINKRL_KERNEL V load(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <class V>
NLINKRL_KERNEL void store(float* p, V v) {
  std::memcpy(p, &v, sizeof v);
}
// Lane 0 copied to every lane: GCC compiles a braced list of the same scalar, or a loop over
// lanes, lane by lane into inserts; a shuffle becomes one broadcast.
template <class V>
NLINKRL_KERNEL V splat(float s) {
  const V v = {s};
  if constexpr (kLanes<V> == 4) return __builtin_shufflevector(v, v, 0, 0, 0, 0);
  else if constexpr (kLanes<V> == 8) return __builtin_shufflevector(v, v, 0, 0, 0, 0, 0, 0, 0, 0);
  else return __builtin_shufflevector(v, v, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0);
}

// The eight partial sums p_0..p_7 of one output as 8 / L registers of L lanes (SSE: p_0..p_3,
// p_4..p_7), combined in the documented order ((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7)).
NLINKRL_KERNEL float combine(const float* p) {
  return ((p[0] + p[1]) + (p[2] + p[3])) + ((p[4] + p[5]) + (p[6] + p[7]));
}
template <class V>
NLINKRL_KERNEL float combine(const V* acc) {
  float p[8];
  std::memcpy(p, acc, sizeof p);
  return combine(p);
}

// Pairwise sums of neighbouring lanes, per 128-bit half (SSE3's and AVX's hadd):
// 4 lanes: [a0+a1, a2+a3, b0+b1, b2+b3]; 8 lanes: [a0+a1, a2+a3, b0+b1, b2+b3 | a4+a5, a6+a7, b4+b5, b6+b7].
NLINKRL_KERNEL v4 hadd(v4 a, v4 b) {
  return __builtin_shufflevector(a, b, 0, 2, 4, 6) + __builtin_shufflevector(a, b, 1, 3, 5, 7);
}
NLINKRL_KERNEL v8 hadd(v8 a, v8 b) {
  return __builtin_shufflevector(a, b, 0, 2, 8, 10, 4, 6, 12, 14) + __builtin_shufflevector(a, b, 1, 3, 9, 11, 5, 7, 13, 15);
}

// Eight outputs at once, each given as its eight partial sums in one register: lane o of the
// result is combine() of output o, with its additions in combine()'s order. Per 128-bit half,
// as AVX's hadd: q0 = [p0123 of outputs 0..3 | p4567 of outputs 0..3].
NLINKRL_KERNEL v8 combine_eight(const v8* a) {
  const v8 q0 = hadd(hadd(a[0], a[1]), hadd(a[2], a[3]));
  const v8 q1 = hadd(hadd(a[4], a[5]), hadd(a[6], a[7]));
  return __builtin_shufflevector(q0, q1, 0, 1, 2, 3, 8, 9, 10, 11) + __builtin_shufflevector(q0, q1, 4, 5, 6, 7, 12, 13, 14, 15);
}

// affine for the R x C outputs of rows i0.., columns j0.. (cols a multiple of 8): each as its
// eight partial sums in registers, the R rows of W and the C columns of x loaded once per
// block of 8 k and used R x C times (independent sums, so the adds pipeline instead of
// waiting on one another).
template <class V, int R, int C>
NLINKRL_KERNEL void affine_tile(const float* W, const float* b, int rows, int cols, const float* x, int i0, int j0,
                                float* y) {
  constexpr int L = kLanes<V>, P = 8 / L;  // P registers hold one output's eight partial sums
  V acc[R][C][P] = {};
  for (int k = 0; k < cols; k += 8) {
    V xv[C][P];
    for (int c = 0; c < C; ++c)
      for (int p = 0; p < P; ++p) xv[c][p] = load<V>(x + static_cast<std::size_t>(j0 + c) * cols + k + L * p);
    for (int r = 0; r < R; ++r) {
      const float* w = W + static_cast<std::size_t>(i0 + r) * cols + k;
      V wv[P];
      for (int p = 0; p < P; ++p) wv[p] = load<V>(w + L * p);
      for (int c = 0; c < C; ++c)
        for (int p = 0; p < P; ++p) acc[r][c][p] += wv[p] * xv[c][p];
    }
  }
  if constexpr (R * C == L) {
    // L outputs combined at once: pairwise sums of lanes (hadd), so that lane o of the result
    // is combine() of output o, with its additions in combine()'s order.
    V a[P][L];  // a[p][o]: register p of output o
    float bias[L], out[L];
    for (int c = 0, o = 0; c < C; ++c)
      for (int r = 0; r < R; ++r, ++o) {
        for (int p = 0; p < P; ++p) a[p][o] = acc[r][c][p];
        bias[o] = b[i0 + r];
      }
    V sum;
    if constexpr (L == 4) {
      // lane o: ((p0 + p1) + (p2 + p3)) from register 0, ((p4 + p5) + (p6 + p7)) from register 1.
      sum = hadd(hadd(a[0][0], a[0][1]), hadd(a[0][2], a[0][3])) + hadd(hadd(a[1][0], a[1][1]), hadd(a[1][2], a[1][3]));
    } else {
      sum = combine_eight(a[0]);
    }
    store(out, load<V>(bias) + sum);
    for (int c = 0, o = 0; c < C; ++c)
      for (int r = 0; r < R; ++r, ++o) y[static_cast<std::size_t>(j0 + c) * rows + i0 + r] = out[o];
  } else {
    for (int c = 0; c < C; ++c)
      for (int r = 0; r < R; ++r)
        y[static_cast<std::size_t>(j0 + c) * rows + i0 + r] = b[i0 + r] + combine(acc[r][c]);
  }
}

template <class V, int R, int C>
NLINKRL_KERNEL void affine_tiles(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y) {
  int j = 0;
  for (; j + C <= n; j += C) {
    int i = 0;
    for (; i + R <= rows; i += R) affine_tile<V, R, C>(W, b, rows, cols, x, i, j, y);
    for (; i < rows; ++i) affine_tile<V, 1, C>(W, b, rows, cols, x, i, j, y);
  }
  for (; j < n; ++j) {
    int i = 0;
    for (; i + R <= rows; i += R) affine_tile<V, R, 1>(W, b, rows, cols, x, i, j, y);
    for (; i < rows; ++i) affine_tile<V, 1, 1>(W, b, rows, cols, x, i, j, y);
  }
}

// The AVX-512 forward: one register holds the eight partial sums of two outputs, rows i and
// i + 1 of one column (lanes 0-7 and 8-15), so each product is still one output's partial
// sum p_l += W(i, k) x(k, j) in ascending k. R (even) x C outputs at a time, R C a multiple of 8.
template <int R, int C>
NLINKRL_KERNEL void affine_tile16(const float* W, const float* b, int rows, int cols, const float* x, int i0, int j0,
                                  float* y) {
  static_assert(R % 2 == 0 && (R * C) % 8 == 0, "pairs of rows, whole groups of eight outputs");
  v16 acc[R / 2][C] = {};
  for (int k = 0; k < cols; k += 8) {
    v16 xv[C];
    for (int c = 0; c < C; ++c) {
      const v8 h = load<v8>(x + static_cast<std::size_t>(j0 + c) * cols + k);
      xv[c] = __builtin_shufflevector(h, h, 0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3, 4, 5, 6, 7);
    }
    for (int r = 0; r < R / 2; ++r) {
      const v8 lo = load<v8>(W + static_cast<std::size_t>(i0 + 2 * r) * cols + k);
      const v8 hi = load<v8>(W + static_cast<std::size_t>(i0 + 2 * r + 1) * cols + k);
      const v16 wv = __builtin_shufflevector(lo, hi, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
      for (int c = 0; c < C; ++c) acc[r][c] += wv * xv[c];
    }
  }
  // Output o = c R + r, its partial sums as one 8-lane register; combined eight at a time.
  v8 a[R * C];
  float bias[R * C], out[R * C];
  for (int c = 0; c < C; ++c)
    for (int r = 0; r < R; ++r) {
      const v16 pair = acc[r / 2][c];
      a[c * R + r] = r % 2 == 0 ? __builtin_shufflevector(pair, pair, 0, 1, 2, 3, 4, 5, 6, 7)
                                : __builtin_shufflevector(pair, pair, 8, 9, 10, 11, 12, 13, 14, 15);
      bias[c * R + r] = b[i0 + r];
    }
  for (int g = 0; g < R * C; g += 8) store(out + g, load<v8>(bias + g) + combine_eight(a + g));
  for (int c = 0; c < C; ++c)
    for (int r = 0; r < R; ++r) y[static_cast<std::size_t>(j0 + c) * rows + i0 + r] = out[c * R + r];
}

// R x C tiles where they fit; the rows and the column left over take the AVX2 tiles.
template <int R, int C>
NLINKRL_KERNEL void affine_tiles16(const float* W, const float* b, int rows, int cols, const float* x, int n,
                                   float* y) {
  int j = 0;
  for (; j + C <= n; j += C) {
    int i = 0;
    for (; i + R <= rows; i += R) affine_tile16<R, C>(W, b, rows, cols, x, i, j, y);
    for (; i < rows; ++i) affine_tile<v8, 1, C>(W, b, rows, cols, x, i, j, y);
  }
  for (; j < n; ++j) {
    int i = 0;
    for (; i + 8 <= rows; i += 8) affine_tile<v8, 8, 1>(W, b, rows, cols, x, i, j, y);
    for (; i < rows; ++i) affine_tile<v8, 1, 1>(W, b, rows, cols, x, i, j, y);
  }
}

// dW(i, k..k+L Wv-1) += sum_j d(i, j) x(k.., j) for rows i0..i0+R-1: the R x L Wv elements held
// in registers through the whole sum over j (ascending), each x segment loaded once per j.
template <class V, int R, int Wv>
NLINKRL_KERNEL void add_outer_tile(const float* d, int rows, const float* x, int cols, int n, float* dW, int i0, int k) {
  constexpr int L = kLanes<V>;
  V acc[R][Wv];
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < Wv; ++v) acc[r][v] = load<V>(dW + static_cast<std::size_t>(i0 + r) * cols + k + L * v);
  for (int j = 0; j < n; ++j) {
    const float* xj = x + static_cast<std::size_t>(j) * cols + k;
    const float* dj = d + static_cast<std::size_t>(j) * rows + i0;
    V xv[Wv];
    for (int v = 0; v < Wv; ++v) xv[v] = load<V>(xj + L * v);
    for (int r = 0; r < R; ++r) {
      const V s = splat<V>(dj[r]);
      for (int v = 0; v < Wv; ++v) acc[r][v] += s * xv[v];
    }
  }
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < Wv; ++v) store(dW + static_cast<std::size_t>(i0 + r) * cols + k + L * v, acc[r][v]);
}

// Columns k in blocks of two registers (8 or 16: eight sums in flight, enough to hide the
// adds' latency), then 8, 4, and one at a time.
template <class V, int R>
NLINKRL_KERNEL void add_outer_rows(const float* d, int rows, const float* x, int cols, int n, float* dW, int i0) {
  constexpr int L = kLanes<V>;
  int k = 0;
  for (; k + 2 * L <= cols; k += 2 * L) add_outer_tile<V, R, 2>(d, rows, x, cols, n, dW, i0, k);
  if constexpr (L == 16)
    for (; k + 16 <= cols; k += 16) add_outer_tile<V, R, 1>(d, rows, x, cols, n, dW, i0, k);
  if constexpr (L >= 8)
    for (; k + 8 <= cols; k += 8) add_outer_tile<v8, R, 1>(d, rows, x, cols, n, dW, i0, k);
  for (; k + 4 <= cols; k += 4) add_outer_tile<v4, R, 1>(d, rows, x, cols, n, dW, i0, k);
  for (; k < cols; ++k)
    for (int r = 0; r < R; ++r) {
      float s = dW[static_cast<std::size_t>(i0 + r) * cols + k];
      for (int j = 0; j < n; ++j) s += d[static_cast<std::size_t>(j) * rows + i0 + r] * x[static_cast<std::size_t>(j) * cols + k];
      dW[static_cast<std::size_t>(i0 + r) * cols + k] = s;
    }
}

// out(k..k+L Wv-1, j) = sum_i W(i, k..) d(i, j) for columns j0..j0+C-1, ascending i from +0:
// the C x L Wv sums in registers, each segment of W's row loaded once per i.
template <class V, int C, int Wv>
NLINKRL_KERNEL void transposed_tile(const float* W, int rows, int cols, const float* d, float* out, int j0, int k) {
  constexpr int L = kLanes<V>;
  V acc[C][Wv] = {};
  for (int i = 0; i < rows; ++i) {
    const float* w = W + static_cast<std::size_t>(i) * cols + k;
    V wv[Wv];
    for (int v = 0; v < Wv; ++v) wv[v] = load<V>(w + L * v);
    for (int c = 0; c < C; ++c) {
      const V s = splat<V>(d[static_cast<std::size_t>(j0 + c) * rows + i]);
      for (int v = 0; v < Wv; ++v) acc[c][v] += wv[v] * s;
    }
  }
  for (int c = 0; c < C; ++c)
    for (int v = 0; v < Wv; ++v) store(out + static_cast<std::size_t>(j0 + c) * cols + k + L * v, acc[c][v]);
}

template <class V, int C>
NLINKRL_KERNEL void transposed_columns(const float* W, int rows, int cols, const float* d, float* out, int j0) {
  constexpr int L = kLanes<V>;
  int k = 0;
  for (; k + 2 * L <= cols; k += 2 * L) transposed_tile<V, C, 2>(W, rows, cols, d, out, j0, k);
  if constexpr (L == 16)
    for (; k + 16 <= cols; k += 16) transposed_tile<V, C, 1>(W, rows, cols, d, out, j0, k);
  if constexpr (L >= 8)
    for (; k + 8 <= cols; k += 8) transposed_tile<v8, C, 1>(W, rows, cols, d, out, j0, k);
  for (; k + 4 <= cols; k += 4) transposed_tile<v4, C, 1>(W, rows, cols, d, out, j0, k);
  for (; k < cols; ++k)
    for (int c = 0; c < C; ++c) {
      float s = 0.0f;
      for (int i = 0; i < rows; ++i) s += W[static_cast<std::size_t>(i) * cols + k] * d[static_cast<std::size_t>(j0 + c) * rows + i];
      out[static_cast<std::size_t>(j0 + c) * cols + k] = s;
    }
}

// The stated sums one output at a time, for a single column of a layer whose width is not a
// multiple of 8 (a network's first layer in a rollout step: a few terms per output).
void affine_scalar(const float* W, const float* b, int rows, int cols, const float* x, float* y) {
  for (int i = 0; i < rows; ++i) {
    const float* w = W + static_cast<std::size_t>(i) * cols;
    float p[8] = {};
    for (int k = 0; k < cols; ++k) p[k % 8] += w[k] * x[k];
    y[i] = b[i] + combine(p);
  }
}

// The entry points at one width. One column (a rollout step): four rows at a time (SSE) or
// eight (AVX); a batch: 2 x 2 outputs at a time (SSE) or 4 x 2 (AVX).
template <class V>
NLINKRL_KERNEL void affine_multiple_of_8(const float* W, const float* b, int rows, int cols, const float* x, int n,
                                         float* y) {
  if constexpr (kLanes<V> == 4) {
    if (n == 1) affine_tiles<V, 4, 1>(W, b, rows, cols, x, n, y);
    else affine_tiles<V, 2, 2>(W, b, rows, cols, x, n, y);
  } else {
    if (n == 1) affine_tiles<V, 8, 1>(W, b, rows, cols, x, n, y);
    else affine_tiles<V, 4, 2>(W, b, rows, cols, x, n, y);
  }
}

template <class V>
NLINKRL_KERNEL void add_outer_at(const float* d, int rows, const float* x, int cols, int n, float* dW) {
  int i = 0;
  for (; i + 4 <= rows; i += 4) add_outer_rows<V, 4>(d, rows, x, cols, n, dW, i);
  for (; i < rows; ++i) add_outer_rows<V, 1>(d, rows, x, cols, n, dW, i);
}

template <class V>
NLINKRL_KERNEL void transposed_product_at(const float* W, int rows, int cols, const float* d, int n, float* out) {
  int j = 0;
  for (; j + 4 <= n; j += 4) transposed_columns<V, 4>(W, rows, cols, d, out, j);
  for (; j < n; ++j) transposed_columns<V, 1>(W, rows, cols, d, out, j);
}

NLINKRL_KERNEL void tanh_at(float* v, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) v[i] = fixed::tanh(v[i]);
}

void affine_sse2(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y) {
  affine_multiple_of_8<v4>(W, b, rows, cols, x, n, y);
}
void add_outer_sse2(const float* d, int rows, const float* x, int cols, int n, float* dW) {
  add_outer_at<v4>(d, rows, x, cols, n, dW);
}
void transposed_product_sse2(const float* W, int rows, int cols, const float* d, int n, float* out) {
  transposed_product_at<v4>(W, rows, cols, d, n, out);
}
void tanh_sse2(float* v, std::size_t size) { tanh_at(v, size); }

#if NLINKRL_HAVE_AVX2_KERNELS
// The same templates at 8 lanes. target("avx2") without "fma": no fused multiply-add can
// appear, whatever the compiler's contraction setting.
[[gnu::target("avx2")]] void affine_avx2(const float* W, const float* b, int rows, int cols, const float* x, int n,
                                         float* y) {
  affine_multiple_of_8<v8>(W, b, rows, cols, x, n, y);
}
[[gnu::target("avx2")]] void add_outer_avx2(const float* d, int rows, const float* x, int cols, int n, float* dW) {
  add_outer_at<v8>(d, rows, x, cols, n, dW);
}
[[gnu::target("avx2")]] void transposed_product_avx2(const float* W, int rows, int cols, const float* d, int n,
                                                     float* out) {
  transposed_product_at<v8>(W, rows, cols, d, n, out);
}
[[gnu::target("avx2")]] void tanh_avx2(float* v, std::size_t size) { tanh_at(v, size); }

// 16 lanes (AVX-512F; its FMA is never used: -ffp-contract=off). The forward pairs two outputs
// per register (affine_tile16); the backward's tiles are the same templates at 16 lanes.
[[gnu::target("avx512f")]] void affine_avx512(const float* W, const float* b, int rows, int cols, const float* x,
                                              int n, float* y) {
  if (n == 1) affine_tiles16<16, 1>(W, b, rows, cols, x, n, y);
  else affine_tiles16<8, 2>(W, b, rows, cols, x, n, y);
}
[[gnu::target("avx512f")]] void add_outer_avx512(const float* d, int rows, const float* x, int cols, int n,
                                                 float* dW) {
  add_outer_at<v16>(d, rows, x, cols, n, dW);
}
[[gnu::target("avx512f")]] void transposed_product_avx512(const float* W, int rows, int cols, const float* d, int n,
                                                          float* out) {
  transposed_product_at<v16>(W, rows, cols, d, n, out);
}
[[gnu::target("avx512f")]] void tanh_avx512(float* v, std::size_t size) { tanh_at(v, size); }
#endif

int resolve_kernels() {
  const char* env = std::getenv("NLINKRL_KERNELS");
  const std::string want = env ? env : "";
  if (want.empty() || want == "auto") {
    for (Kernels k : {Kernels::kAvx512, Kernels::kAvx2})
      if (kernels_available(k)) return static_cast<int>(k);
    return static_cast<int>(Kernels::kSse2);
  }
  for (Kernels k : {Kernels::kSse2, Kernels::kAvx2, Kernels::kAvx512})
    if (want == kernels_name(k)) {
      if (!kernels_available(k)) throw UserError(fmt::format("NLINKRL_KERNELS={}: this CPU has no {}", want, want));
      return static_cast<int>(k);
    }
  throw UserError(fmt::format("NLINKRL_KERNELS must be sse2, avx2, avx512 or auto, got '{}'", want));
}

std::atomic<int> g_kernels{-1};  // -1: not chosen yet

}  // namespace

const char* kernels_name(Kernels k) {
  return k == Kernels::kAvx512 ? "avx512" : k == Kernels::kAvx2 ? "avx2" : "sse2";
}

bool kernels_available(Kernels k) {
  if (k == Kernels::kSse2) return true;
#if NLINKRL_HAVE_AVX2_KERNELS
  if (k == Kernels::kAvx512) return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("avx512f");
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

Kernels kernels() {
  int k = g_kernels.load(std::memory_order_relaxed);
  if (k < 0) {
    k = resolve_kernels();
    g_kernels.store(k, std::memory_order_relaxed);
  }
  return static_cast<Kernels>(k);
}

void use_kernels(Kernels k) {
  if (!kernels_available(k)) throw UserError(fmt::format("this CPU has no {} kernels", kernels_name(k)));
  g_kernels.store(static_cast<int>(k), std::memory_order_relaxed);
}

namespace {
bool avx2() {
#if NLINKRL_HAVE_AVX2_KERNELS
  return kernels() != Kernels::kSse2;
#else
  return false;
#endif
}
bool avx512() {
#if NLINKRL_HAVE_AVX2_KERNELS
  return kernels() == Kernels::kAvx512;
#else
  return false;
#endif
}
}  // namespace

#if NLINKRL_HAVE_AVX2_KERNELS
#define NLINKRL_DISPATCH(name, ...) \
  (avx512() ? name##_avx512(__VA_ARGS__) : avx2() ? name##_avx2(__VA_ARGS__) : name##_sse2(__VA_ARGS__))
#else
#define NLINKRL_DISPATCH(name, ...) name##_sse2(__VA_ARGS__)
#endif

namespace {

// affine()'s zero-padded copies, one pair per thread.
struct PadScratch {
  std::vector<float> w, x;
};
PadScratch& pad_scratch() {
  thread_local PadScratch s;
  return s;
}

}  // namespace

void prepare_thread() { pad_scratch(); }

void affine(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y) {
  // Every path computes the documented sums (tests/test_fixed_math.cpp); only the speed differs.
  if (cols % 8 == 0) return NLINKRL_DISPATCH(affine, W, b, rows, cols, x, n, y);
  if (n == 1) return affine_scalar(W, b, rows, cols, x, y);
  // Other widths: W and x zero-padded to a multiple of 8 first. A padded term adds 0 * 0 = +0
  // to its partial sum, which leaves it as it is (a sum that starts at +0 is never -0).
  const int padded = (cols + 7) / 8 * 8;
  std::vector<float>& w_pad = pad_scratch().w;
  std::vector<float>& x_pad = pad_scratch().x;
  w_pad.assign(static_cast<std::size_t>(rows) * padded, 0.0f);
  x_pad.assign(static_cast<std::size_t>(n) * padded, 0.0f);
  for (int i = 0; i < rows; ++i)
    std::memcpy(w_pad.data() + static_cast<std::size_t>(i) * padded, W + static_cast<std::size_t>(i) * cols,
                sizeof(float) * cols);
  for (int j = 0; j < n; ++j)
    std::memcpy(x_pad.data() + static_cast<std::size_t>(j) * padded, x + static_cast<std::size_t>(j) * cols,
                sizeof(float) * cols);
  NLINKRL_DISPATCH(affine, w_pad.data(), b, rows, padded, x_pad.data(), n, y);
}

void tanh_in_place(float* v, std::size_t size) { NLINKRL_DISPATCH(tanh, v, size); }

void add_outer(const float* d, int rows, const float* x, int cols, int n, float* dW) {
  NLINKRL_DISPATCH(add_outer, d, rows, x, cols, n, dW);
}

void add_row_sums(const float* d, int rows, int n, float* db) {
  for (int j = 0; j < n; ++j) {
    const float* dj = d + static_cast<std::size_t>(j) * rows;
    for (int i = 0; i < rows; ++i) db[i] += dj[i];
  }
}

void transposed_product(const float* W, int rows, int cols, const float* d, int n, float* out) {
  NLINKRL_DISPATCH(transposed_product, W, rows, cols, d, n, out);
}

double sum(const float* v, std::size_t size) {
  double s = 0;
  for (std::size_t i = 0; i < size; ++i) s += v[i];
  return s;
}

}  // namespace nlinkrl::fixed
