// Proximal Policy Optimisation, the update half (Schulman et al. 2017; Stable-Baselines3's
// PPO.train): n_epochs passes over the rollout in shuffled minibatches, clipped surrogate,
// plain MSE value loss, advantages normalised per minibatch, gradient-norm clipping, Adam.
#pragma once

#include <cstdint>
#include <random>

#include "nlinkrl/io/torch_plugin.hpp"
#include "nlinkrl/rl/ppo_config.hpp"
#include "nlinkrl/rl/actor_critic.hpp"
#include "nlinkrl/rl/flat_adam.hpp"
#include "nlinkrl/rl/rollout_buffer.hpp"

namespace nlinkrl {

struct PpoLosses {
  double loss = 0;          // the last minibatch's total loss (the paper's lambda_l test)
  double policy_loss = 0;   // means over the last epoch's minibatches
  double value_loss = 0;
  double entropy = 0;
  double approx_kl = 0;
  double clip_fraction = 0;
};

// Loss terms and d loss / d params of one minibatch by analytic backpropagation (the fast
// path; `ppo.backend = "torch"` takes LibTorch's autograd instead, and tests compare both).
// obs: D x B columns; the other arrays have B entries; grad is overwritten.
PpoLosses ppo_gradient(const ActorCritic& policy, const Eigen::Ref<const Eigen::MatrixXf>& obs,
                       const float* actions, const float* old_log_prob, const float* advantages,
                       const float* returns, const PpoConfig& c, Eigen::VectorXf& grad);
// The same through LibTorch's autograd (its plugin, io/torch_plugin.hpp, loaded on first use).
PpoLosses ppo_gradient_autograd(ActorCritic& policy, const Eigen::Ref<const Eigen::MatrixXf>& obs,
                                const float* actions, const float* old_log_prob, const float* advantages,
                                const float* returns, const PpoConfig& c, Eigen::VectorXf& grad);

// The network's parameter layout for the plugin's autograd (no minibatch yet).
AutogradBatch autograd_layout(const ActorCritic& policy);

class Ppo {
 public:
  Ppo(ActorCritic& policy, const PpoConfig& config);
  // One update from a full buffer; the minibatch order comes from `rng`. progress_remaining
  // (rl/ppo_schedule.hpp: 1 - timesteps / budget) sets the scheduled learning rate and clip
  // range; constant schedules ignore it.
  PpoLosses update(const RolloutBuffer& buffer, std::mt19937_64& rng, double progress_remaining);
  FlatAdam& optimizer() { return adam_; }
  const FlatAdam& optimizer() const { return adam_; }

 private:
  ActorCritic& policy_;
  PpoConfig c_;
  FlatAdam adam_;
  Eigen::VectorXf grad_;
  Eigen::MatrixXf mb_obs_;
  std::vector<float> mb_act_, mb_old_, mb_adv_, mb_ret_;
};

}  // namespace nlinkrl
