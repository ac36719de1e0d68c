// The dense layers of the networks in a summation order fixed here, not by a BLAS kernel, an
// Eigen packet width or the batch size: each output is the same bits whichever path computes
// it, on every machine, and a forward of one column equals the same column of a batch (so
// the log-probability recorded while sampling is the one the update recomputes).
// Matrices: W row-major rows x cols (LibTorch's [out, in] layout); batches column-major, one
// column per sample (x: cols x n, y: rows x n).
//
// Each kernel exists at three widths: SSE2 (four lanes, every x86-64 CPU), AVX2 (eight) and
// AVX-512F (sixteen), the widest the CPU has chosen at run time. All compute the sums stated
// below lane for lane, with no fused multiply-add, so they give the same bits; only the speed
// differs.
#pragma once

#include <cstddef>

// AVX2 entry points need GCC's or Clang's target attribute and an x86-64 CPU check
// (util/fixed_dense.cpp, rl/flat_adam.cpp).
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define NLINKRL_HAVE_AVX2_KERNELS 1
#else
#define NLINKRL_HAVE_AVX2_KERNELS 0
#endif

namespace nlinkrl::fixed {

// The widths are ordered, each implies the ones before it; they also set the dynamics' lanes
// (env/chain_dynamics) and Adam's (AVX2 from kAvx2 on).
enum class Kernels { kSse2, kAvx2, kAvx512 };
const char* kernels_name(Kernels k);  // "sse2", "avx2", "avx512"
bool kernels_available(Kernels k);    // does this CPU run them
// The width in use: NLINKRL_KERNELS (sse2, avx2, avx512 or auto) if set, else the widest this CPU has.
// A bad or unavailable NLINKRL_KERNELS is a UserError at the first call.
Kernels kernels();
void use_kernels(Kernels k);  // UserError if this CPU lacks them (tests compare the widths)

// Sets up this thread's scratch for the kernels now. Its first use registers a thread-local
// destructor, which takes the dynamic loader's lock: a thread that starts loading LibTorch in
// the background (io/torch_plugin.hpp) calls this first, or its first update waits for the load.
void prepare_thread();

// y(i, j) = b(i) + t(i, j), where t sums W(i, k) x(k, j) in eight partial sums
// p_l = sum over k = l mod 8, in ascending k, then ((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7)).
void affine(const float* W, const float* b, int rows, int cols, const float* x, int n, float* y);

// v = tanh(v) element-wise (fixed::tanh).
void tanh_in_place(float* v, std::size_t size);

// The backward pieces, every sum in ascending order of its index:
// dW(i, k) += sum_j d(i, j) x(k, j)          (d: rows x n, x: cols x n)
void add_outer(const float* d, int rows, const float* x, int cols, int n, float* dW);
// db(i) += sum_j d(i, j)
void add_row_sums(const float* d, int rows, int n, float* db);
// out(k, j) = sum_i W(i, k) d(i, j)          (out: cols x n)
void transposed_product(const float* W, int rows, int cols, const float* d, int n, float* out);

// sum of v[0..size) in ascending order, in double.
double sum(const float* v, std::size_t size);

}  // namespace nlinkrl::fixed
