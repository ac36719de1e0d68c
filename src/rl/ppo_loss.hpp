// The autograd backend's loss for one minibatch (ppo.cpp), private to rl/ and its tests
// (tests/test_rl.cpp checks it against hand-worked values).
#pragma once

#include <torch/script.h>

#include "nlinkrl/rl/ppo_config.hpp"

namespace nlinkrl {

// The three loss terms of PPO's objective and their sum (loss), with the probability ratio.
struct PpoLossTerms {
  torch::Tensor policy_loss, value_loss, entropy_loss, loss, ratio;
};
PpoLossTerms ppo_loss(const torch::Tensor& log_prob, const torch::Tensor& old_log_prob,
                      torch::Tensor advantages, const torch::Tensor& returns,
                      const torch::Tensor& values, const torch::Tensor& entropy, const PpoConfig& c);

}  // namespace nlinkrl
