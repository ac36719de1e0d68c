// The optimiser of the PPO update, on the one flat parameter vector of ActorCritic.
#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace nlinkrl {

// Adam on one flat parameter vector, numerically as torch.optim.Adam (betas 0.9, 0.999).
class FlatAdam {
 public:
  FlatAdam(std::int64_t size, double lr, double eps);
  void step(float* params, const float* grad);
  void set_learning_rate(double lr) { lr_ = static_cast<float>(lr); }  // a schedule's value
  Eigen::VectorXf& exp_avg() { return m_; }
  Eigen::VectorXf& exp_avg_sq() { return v_; }
  std::int64_t& steps() { return t_; }
  const Eigen::VectorXf& exp_avg() const { return m_; }
  const Eigen::VectorXf& exp_avg_sq() const { return v_; }
  std::int64_t steps() const { return t_; }

 private:
  float lr_, eps_, beta1_ = 0.9f, beta2_ = 0.999f;
  std::int64_t t_ = 0;
  Eigen::VectorXf m_, v_;
};

}  // namespace nlinkrl
