// The policy's two action distributions, written once for the rollout's sampling (trainer)
// and the update's analytic gradient (ppo_gradient), in fixed_math so that a recorded
// log-probability is the same bits on every machine and equals the one the update recomputes.
//   continuous: a ~ N(mean, sigma^2), sigma = exp(log_std) (state-independent), force =
//               clip(a, -1, 1) f_cart; the buffer keeps the unclipped a.
//   discrete:   two logits (l0, l1), a = 1 pushes with +f_cart, a = 0 with -f_cart.
// Acting deterministically (evaluation, ActorController) takes the mean, or the larger logit.
// The same maths exist twice more, in other languages, each checked against this code: the
// autograd backend's evaluate_actions (tests/test_rl.cpp compares the gradients) and the
// TorchScript export (rl/actor_export) with its Eigen fast path (eval/mlp_controller), which
// io/policy_controller checks against the module on load.
#pragma once

#include <algorithm>

#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl {

constexpr float kLogSqrt2Pi = 0.918938533204672742f;  // log sqrt(2 pi)

struct GaussianHead {
  explicit GaussianHead(float log_std_)
      : log_std(log_std_),
        sigma(static_cast<float>(fixed::exp(log_std_))),
        inv_sigma(static_cast<float>(fixed::exp(-static_cast<double>(log_std_)))) {}
  float log_std, sigma, inv_sigma;

  float sample(float mean, double standard_normal) const {
    return mean + sigma * static_cast<float>(standard_normal);
  }
  float z(float a, float mean) const { return (a - mean) * inv_sigma; }  // standardised action
  float log_prob(float z) const { return -0.5f * z * z - log_std - kLogSqrt2Pi; }
  float entropy() const { return 0.5f + kLogSqrt2Pi + log_std; }
  // d log pi / d mean = z / sigma;  d log pi / d log_std = z^2 - 1;  d entropy / d log_std = 1.
  float dlogp_dmean(float z) const { return z * inv_sigma; }
  static float dlogp_dlog_std(float z) { return z * z - 1.0f; }
  // The force on the cart for action a (a sample, or the mean): clip(a, -1, 1) f_cart.
  static double force(float a, double force_max) {
    return std::clamp(static_cast<double>(a), -1.0, 1.0) * force_max;
  }
};

struct TwoWayHead {
  TwoWayHead(float l0_, float l1_) : l0(l0_), l1(l1_) {
    const float mx = std::max(l0, l1);
    lse = mx + static_cast<float>(fixed::log(fixed::exp(l0 - mx) + fixed::exp(l1 - mx)));
    p1 = static_cast<float>(fixed::exp(l1 - lse));
  }
  float l0, l1, lse, p1;  // log-sum-exp of the logits, P(a = 1)

  int sample(double uniform01) const { return uniform01 < p1 ? 1 : 0; }
  float log_prob(int a) const { return (a == 1 ? l1 : l0) - lse; }
  float entropy() const { return -((1.0f - p1) * (l0 - lse) + p1 * (l1 - lse)); }
  // d log pi(a) / d l_j = [j = a] - p_j;  d entropy / d l_j = -p_j (log p_j + entropy).
  float dlogp_dlogit(int a, int j) const { return (j == a ? 1.0f : 0.0f) - p(j); }
  float dentropy_dlogit(int j) const {
    return -p(j) * (static_cast<float>(fixed::log(std::max(p(j), 1e-30f))) + entropy());
  }
  float p(int j) const { return j == 1 ? p1 : 1.0f - p1; }
  // The deterministic action: the larger logit (a tie gives 0, as torch.argmax does).
  static int mode(float l0, float l1) { return l1 > l0 ? 1 : 0; }
  static double force(int a, double force_max) { return a == 1 ? force_max : -force_max; }
};

}  // namespace nlinkrl
