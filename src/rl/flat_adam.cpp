#include "nlinkrl/rl/flat_adam.hpp"

#include <cmath>
#include <cstdint>

#include "nlinkrl/util/fixed_dense.hpp"
#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl {

FlatAdam::FlatAdam(std::int64_t size, double lr, double eps)
    : lr_(static_cast<float>(lr)), eps_(static_cast<float>(eps)),
      m_(Eigen::VectorXf::Zero(size)), v_(Eigen::VectorXf::Zero(size)) {}

namespace {

// As torch.optim.Adam: p -= lr / bias1 * m / (sqrt(v) / sqrt(bias2) + eps), element by element.
// Element-wise IEEE operations (sqrt and division correctly rounded), so the SSE2 and the AVX2
// loop give the same bits; the kernels' width decides which runs (util/fixed_dense.hpp).
struct AdamStep {
  float beta1, beta2, step, root_bias2, eps;
};

[[gnu::always_inline]] inline void adam_loop(const AdamStep& a, std::int64_t n, float* params, const float* grad,
                                             float* m, float* v) {
  // Copies: the stores through m, v and params could otherwise alias `a` for the vectoriser.
  const float beta1 = a.beta1, beta2 = a.beta2, step = a.step, root_bias2 = a.root_bias2, eps = a.eps;
  for (std::int64_t i = 0; i < n; ++i) {
    m[i] = beta1 * m[i] + (1.0f - beta1) * grad[i];
    v[i] = beta2 * v[i] + (1.0f - beta2) * (grad[i] * grad[i]);
    params[i] -= step * m[i] / (std::sqrt(v[i]) / root_bias2 + eps);
  }
}

void adam_sse2(const AdamStep& a, std::int64_t n, float* params, const float* grad, float* m, float* v) {
  adam_loop(a, n, params, grad, m, v);
}

#if NLINKRL_HAVE_AVX2_KERNELS
[[gnu::target("avx2")]] void adam_avx2(const AdamStep& a, std::int64_t n, float* params, const float* grad, float* m,
                                       float* v) {
  adam_loop(a, n, params, grad, m, v);
}
#endif

}  // namespace

void FlatAdam::step(float* params, const float* grad) {
  ++t_;
  const float bias1 = static_cast<float>(1.0 - fixed::pow(beta1_, static_cast<double>(t_)));
  const float bias2 = static_cast<float>(1.0 - fixed::pow(beta2_, static_cast<double>(t_)));
  const AdamStep a{beta1_, beta2_, lr_ / bias1, std::sqrt(bias2), eps_};
#if NLINKRL_HAVE_AVX2_KERNELS
  if (fixed::kernels() != fixed::Kernels::kSse2) return adam_avx2(a, m_.size(), params, grad, m_.data(), v_.data());
#endif
  adam_sse2(a, m_.size(), params, grad, m_.data(), v_.data());
}

}  // namespace nlinkrl
