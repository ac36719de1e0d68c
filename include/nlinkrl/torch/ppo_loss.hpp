// The PPO loss in LibTorch tensors, for the autograd backend (ppo.backend = "torch") and the
// tests that check the analytic gradient against it.
#pragma once

#include <torch/script.h>

#include "nlinkrl/rl/ppo_config.hpp"

namespace nlinkrl {

struct PpoLossTerms {
  torch::Tensor policy_loss, value_loss, entropy_loss, loss, ratio;
};
PpoLossTerms ppo_loss(const torch::Tensor& log_prob, const torch::Tensor& old_log_prob,
                      torch::Tensor advantages, const torch::Tensor& returns,
                      const torch::Tensor& values, const torch::Tensor& entropy, const PpoConfig& c);

}  // namespace nlinkrl
