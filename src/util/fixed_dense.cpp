#include "nlinkrl/util/fixed_dense.hpp"

#include <vector>

#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl::fixed {
namespace {

constexpr int kParts = 8;

inline float combine(const float* p, int stride) {
  return ((p[0] + p[stride]) + (p[2 * stride] + p[3 * stride])) +
         ((p[4 * stride] + p[5 * stride]) + (p[6 * stride] + p[7 * stride]));
}

// Few columns: each output as eight running sums along W's row (the compiler may put the
// eight in one vector register; each lane still adds in the same order).
void affine_rows(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y) {
  for (int j = 0; j < n; ++j) {
    const float* xj = x + static_cast<std::size_t>(j) * cols;
    float* yj = y + static_cast<std::size_t>(j) * rows;
    for (int i = 0; i < rows; ++i) {
      const float* w = W + static_cast<std::size_t>(i) * cols;
      float p[kParts] = {};
      int k0 = 0;
      for (; k0 + kParts <= cols; k0 += kParts)
        for (int l = 0; l < kParts; ++l) p[l] += w[k0 + l] * xj[k0 + l];
      for (int k = k0; k < cols; ++k) p[k - k0] += w[k] * xj[k];
      yj[i] = b[i] + combine(p, 1);
    }
  }
}

// Many columns: W transposed once, then every column as eight running sums per output,
// vectorised over the outputs.
void affine_columns(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y) {
  thread_local std::vector<float> wt, parts;
  wt.resize(static_cast<std::size_t>(rows) * cols);
  parts.resize(static_cast<std::size_t>(kParts) * rows);
  for (int i = 0; i < rows; ++i)
    for (int k = 0; k < cols; ++k) wt[static_cast<std::size_t>(k) * rows + i] = W[static_cast<std::size_t>(i) * cols + k];
  for (int j = 0; j < n; ++j) {
    const float* xj = x + static_cast<std::size_t>(j) * cols;
    float* yj = y + static_cast<std::size_t>(j) * rows;
    float* p = parts.data();
    for (std::size_t i = 0; i < parts.size(); ++i) p[i] = 0.0f;
    for (int k = 0; k < cols; ++k) {
      const float xk = xj[k];
      const float* wk = wt.data() + static_cast<std::size_t>(k) * rows;
      float* pl = p + static_cast<std::size_t>(k % kParts) * rows;
      for (int i = 0; i < rows; ++i) pl[i] += wk[i] * xk;
    }
    for (int i = 0; i < rows; ++i) yj[i] = b[i] + combine(p + i, rows);
  }
}

}  // namespace

void affine(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y) {
  // Both paths compute the same bits (tests/test_fixed_math.cpp); only the speed differs.
  if (n >= kParts && rows >= kParts) affine_columns(W, b, rows, cols, x, n, y);
  else affine_rows(W, b, rows, cols, x, n, y);
}

void tanh_in_place(float* v, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) v[i] = fixed::tanh(v[i]);
}

void add_outer(const float* d, int rows, const float* x, int cols, int n, float* dW) {
  for (int i = 0; i < rows; ++i) {
    float* row = dW + static_cast<std::size_t>(i) * cols;
    for (int j = 0; j < n; ++j) {
      const float dij = d[static_cast<std::size_t>(j) * rows + i];
      const float* xj = x + static_cast<std::size_t>(j) * cols;
      for (int k = 0; k < cols; ++k) row[k] += dij * xj[k];
    }
  }
}

void add_row_sums(const float* d, int rows, int n, float* db) {
  for (int j = 0; j < n; ++j) {
    const float* dj = d + static_cast<std::size_t>(j) * rows;
    for (int i = 0; i < rows; ++i) db[i] += dj[i];
  }
}

void transposed_product(const float* W, int rows, int cols, const float* d, int n, float* out) {
  for (int j = 0; j < n; ++j) {
    float* o = out + static_cast<std::size_t>(j) * cols;
    for (int k = 0; k < cols; ++k) o[k] = 0.0f;
    for (int i = 0; i < rows; ++i) {
      const float dij = d[static_cast<std::size_t>(j) * rows + i];
      const float* w = W + static_cast<std::size_t>(i) * cols;
      for (int k = 0; k < cols; ++k) o[k] += w[k] * dij;
    }
  }
}

double sum(const float* v, std::size_t size) {
  double s = 0;
  for (std::size_t i = 0; i < size; ++i) s += v[i];
  return s;
}

}  // namespace nlinkrl::fixed
