#include "nlinkrl/util/fixed_dense.hpp"

#include <cstring>
#include <vector>

#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl::fixed {
namespace {

// Four floats in one SSE register (GCC and Clang vector extension). Lane-wise + and * round
// each lane as the scalar operation does (no contraction: -ffp-contract=off), so a kernel
// vectorised over independent sums gives the bits of the scalar loop it replaces.
typedef float v4 __attribute__((vector_size(16)));

inline v4 load4(const float* p) {
  v4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(float* p, v4 v) { std::memcpy(p, &v, sizeof v); }
inline v4 splat(float s) { return v4{s, s, s, s}; }

// The eight partial sums p_0..p_7 as two registers (lo: p_0..p_3, hi: p_4..p_7), combined in
// the documented order ((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7)).
inline float combine(v4 lo, v4 hi) {
  return ((lo[0] + lo[1]) + (lo[2] + lo[3])) + ((hi[0] + hi[1]) + (hi[2] + hi[3]));
}

// affine for the R x C outputs of rows i0.., columns j0.. (cols a multiple of 8): each as its
// eight partial sums in two registers, the R rows of W and the C columns of x loaded once per block of 8 k and used
// R x C times (independent sums, so the adds pipeline instead of waiting on one another).
template <int R, int C>
[[gnu::always_inline]] inline void affine_tile(const float* W, const float* b, int rows, int cols, const float* x, int i0, int j0,
                        float* y) {
  v4 lo[R][C] = {}, hi[R][C] = {};
  for (int k = 0; k < cols; k += 8) {
    v4 xl[C], xh[C];
    for (int c = 0; c < C; ++c) {
      const float* xc = x + static_cast<std::size_t>(j0 + c) * cols + k;
      xl[c] = load4(xc);
      xh[c] = load4(xc + 4);
    }
    for (int r = 0; r < R; ++r) {
      const float* w = W + static_cast<std::size_t>(i0 + r) * cols + k;
      const v4 wl = load4(w), wh = load4(w + 4);
      for (int c = 0; c < C; ++c) {
        lo[r][c] += wl * xl[c];
        hi[r][c] += wh * xh[c];
      }
    }
  }
  if constexpr (R * C == 4) {
    // Four outputs combined at once: lane o of lane(v, l) is partial sum l of output o, so
    // the lane-wise sums are combine()'s, output by output.
    v4 l[4], h[4];
    float bias[4], out[4];
    for (int c = 0, o = 0; c < C; ++c)
      for (int r = 0; r < R; ++r, ++o) {
        l[o] = lo[r][c];
        h[o] = hi[r][c];
        bias[o] = b[i0 + r];
      }
    const auto lane = [](const v4* v, int k) { return v4{v[0][k], v[1][k], v[2][k], v[3][k]}; };
    const v4 sum_lo = (lane(l, 0) + lane(l, 1)) + (lane(l, 2) + lane(l, 3));
    const v4 sum_hi = (lane(h, 0) + lane(h, 1)) + (lane(h, 2) + lane(h, 3));
    store4(out, load4(bias) + (sum_lo + sum_hi));
    for (int c = 0, o = 0; c < C; ++c)
      for (int r = 0; r < R; ++r, ++o) y[static_cast<std::size_t>(j0 + c) * rows + i0 + r] = out[o];
  } else {
    for (int c = 0; c < C; ++c)
      for (int r = 0; r < R; ++r)
        y[static_cast<std::size_t>(j0 + c) * rows + i0 + r] = b[i0 + r] + combine(lo[r][c], hi[r][c]);
  }
}

template <int R, int C>
void affine_tiles(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y) {
  int j = 0;
  for (; j + C <= n; j += C) {
    int i = 0;
    for (; i + R <= rows; i += R) affine_tile<R, C>(W, b, rows, cols, x, i, j, y);
    for (; i < rows; ++i) affine_tile<1, C>(W, b, rows, cols, x, i, j, y);
  }
  for (; j < n; ++j) {
    int i = 0;
    for (; i + R <= rows; i += R) affine_tile<R, 1>(W, b, rows, cols, x, i, j, y);
    for (; i < rows; ++i) affine_tile<1, 1>(W, b, rows, cols, x, i, j, y);
  }
}

// dW(i, k..k+4Wv-1) += sum_j d(i, j) x(k.., j) for rows i0..i0+R-1: the R x 4Wv elements held in
// registers through the whole sum over j (ascending), each x segment loaded once per j.
template <int R, int Wv>
[[gnu::always_inline]] inline void add_outer_tile(const float* d, int rows, const float* x, int cols, int n, float* dW, int i0, int k) {
  v4 acc[R][Wv];
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < Wv; ++v) acc[r][v] = load4(dW + static_cast<std::size_t>(i0 + r) * cols + k + 4 * v);
  for (int j = 0; j < n; ++j) {
    const float* xj = x + static_cast<std::size_t>(j) * cols + k;
    const float* dj = d + static_cast<std::size_t>(j) * rows + i0;
    v4 xv[Wv];
    for (int v = 0; v < Wv; ++v) xv[v] = load4(xj + 4 * v);
    for (int r = 0; r < R; ++r) {
      const v4 s = splat(dj[r]);
      for (int v = 0; v < Wv; ++v) acc[r][v] += s * xv[v];
    }
  }
  for (int r = 0; r < R; ++r)
    for (int v = 0; v < Wv; ++v) store4(dW + static_cast<std::size_t>(i0 + r) * cols + k + 4 * v, acc[r][v]);
}

template <int R>
void add_outer_rows(const float* d, int rows, const float* x, int cols, int n, float* dW, int i0) {
  int k = 0;
  for (; k + 8 <= cols; k += 8) add_outer_tile<R, 2>(d, rows, x, cols, n, dW, i0, k);
  for (; k + 4 <= cols; k += 4) add_outer_tile<R, 1>(d, rows, x, cols, n, dW, i0, k);
  for (; k < cols; ++k)
    for (int r = 0; r < R; ++r) {
      float s = dW[static_cast<std::size_t>(i0 + r) * cols + k];
      for (int j = 0; j < n; ++j) s += d[static_cast<std::size_t>(j) * rows + i0 + r] * x[static_cast<std::size_t>(j) * cols + k];
      dW[static_cast<std::size_t>(i0 + r) * cols + k] = s;
    }
}

// out(k..k+4Wv-1, j) = sum_i W(i, k..) d(i, j) for columns j0..j0+C-1, ascending i from +0:
// the C x 4Wv sums in registers, each segment of W's row loaded once per i.
template <int C, int Wv>
[[gnu::always_inline]] inline void transposed_tile(const float* W, int rows, int cols, const float* d, float* out, int j0, int k) {
  v4 acc[C][Wv] = {};
  for (int i = 0; i < rows; ++i) {
    const float* w = W + static_cast<std::size_t>(i) * cols + k;
    v4 wv[Wv];
    for (int v = 0; v < Wv; ++v) wv[v] = load4(w + 4 * v);
    for (int c = 0; c < C; ++c) {
      const v4 s = splat(d[static_cast<std::size_t>(j0 + c) * rows + i]);
      for (int v = 0; v < Wv; ++v) acc[c][v] += wv[v] * s;
    }
  }
  for (int c = 0; c < C; ++c)
    for (int v = 0; v < Wv; ++v) store4(out + static_cast<std::size_t>(j0 + c) * cols + k + 4 * v, acc[c][v]);
}

template <int C>
void transposed_columns(const float* W, int rows, int cols, const float* d, float* out, int j0) {
  int k = 0;
  for (; k + 8 <= cols; k += 8) transposed_tile<C, 2>(W, rows, cols, d, out, j0, k);
  for (; k + 4 <= cols; k += 4) transposed_tile<C, 1>(W, rows, cols, d, out, j0, k);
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
    y[i] = b[i] + combine(load4(p), load4(p + 4));
  }
}

}  // namespace

void affine(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y) {
  // One column (a rollout step): four rows at a time; a batch: 2 x 2 outputs at a time.
  // Every path computes the documented sums (tests/test_fixed_math.cpp); only the speed differs.
  if (cols % 8 == 0) {
    if (n == 1) affine_tiles<4, 1>(W, b, rows, cols, x, n, y);
    else affine_tiles<2, 2>(W, b, rows, cols, x, n, y);
    return;
  }
  if (n == 1) return affine_scalar(W, b, rows, cols, x, y);
  // Other widths: W and x zero-padded to a multiple of 8 first. A padded term adds 0 * 0 = +0
  // to its partial sum, which leaves it as it is (a sum that starts at +0 is never -0).
  const int padded = (cols + 7) / 8 * 8;
  thread_local std::vector<float> w_pad, x_pad;
  w_pad.assign(static_cast<std::size_t>(rows) * padded, 0.0f);
  x_pad.assign(static_cast<std::size_t>(n) * padded, 0.0f);
  for (int i = 0; i < rows; ++i)
    std::memcpy(w_pad.data() + static_cast<std::size_t>(i) * padded, W + static_cast<std::size_t>(i) * cols,
                sizeof(float) * cols);
  for (int j = 0; j < n; ++j)
    std::memcpy(x_pad.data() + static_cast<std::size_t>(j) * padded, x + static_cast<std::size_t>(j) * cols,
                sizeof(float) * cols);
  affine_tiles<2, 2>(w_pad.data(), b, rows, padded, x_pad.data(), n, y);
}

void tanh_in_place(float* v, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) v[i] = fixed::tanh(v[i]);
}

void add_outer(const float* d, int rows, const float* x, int cols, int n, float* dW) {
  int i = 0;
  for (; i + 4 <= rows; i += 4) add_outer_rows<4>(d, rows, x, cols, n, dW, i);
  for (; i < rows; ++i) add_outer_rows<1>(d, rows, x, cols, n, dW, i);
}

void add_row_sums(const float* d, int rows, int n, float* db) {
  for (int j = 0; j < n; ++j) {
    const float* dj = d + static_cast<std::size_t>(j) * rows;
    for (int i = 0; i < rows; ++i) db[i] += dj[i];
  }
}

void transposed_product(const float* W, int rows, int cols, const float* d, int n, float* out) {
  int j = 0;
  for (; j + 4 <= n; j += 4) transposed_columns<4>(W, rows, cols, d, out, j);
  for (; j < n; ++j) transposed_columns<1>(W, rows, cols, d, out, j);
}

double sum(const float* v, std::size_t size) {
  double s = 0;
  for (std::size_t i = 0; i < size; ++i) s += v[i];
  return s;
}

}  // namespace nlinkrl::fixed
