#include "nlinkrl/rl/flat_adam.hpp"

#include <cmath>

#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl {

FlatAdam::FlatAdam(std::int64_t size, double lr, double eps)
    : lr_(static_cast<float>(lr)), eps_(static_cast<float>(eps)),
      m_(Eigen::VectorXf::Zero(size)), v_(Eigen::VectorXf::Zero(size)) {}

void FlatAdam::step(float* params, const float* grad) {
  const Eigen::Index n = m_.size();
  ++t_;
  const float bias1 = static_cast<float>(1.0 - fixed::pow(beta1_, static_cast<double>(t_)));
  const float bias2 = static_cast<float>(1.0 - fixed::pow(beta2_, static_cast<double>(t_)));
  const float step = lr_ / bias1, root_bias2 = std::sqrt(bias2);
  float* m = m_.data();
  float* v = v_.data();
  // As torch.optim.Adam: p -= lr / bias1 * m / (sqrt(v) / sqrt(bias2) + eps), element by element.
  for (Eigen::Index i = 0; i < n; ++i) {
    m[i] = beta1_ * m[i] + (1.0f - beta1_) * grad[i];
    v[i] = beta2_ * v[i] + (1.0f - beta2_) * (grad[i] * grad[i]);
    params[i] -= step * m[i] / (std::sqrt(v[i]) / root_bias2 + eps_);
  }
}

}  // namespace nlinkrl
