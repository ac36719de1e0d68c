// PPO's hyperparameters ([ppo] in a config file), with their defaults: the paper's Table 2
// where it gives one, otherwise Stable-Baselines3's.
#pragma once

#include <array>
#include <string>

#include "nlinkrl/util/choice.hpp"

namespace nlinkrl {

// How the learning rate and the clip range follow the training: constant, or linear to 0 at
// the budget (rl/ppo_schedule.hpp).
enum class RateSchedule { kConstant, kLinear };
template <>
struct ChoiceNames<RateSchedule> {
  static constexpr std::array<const char*, 2> names{"constant", "linear"};
};

// Where PPO's gradients come from: the analytic Eigen code, or LibTorch's autograd.
enum class Backend { kEigen, kTorch };
template <>
struct ChoiceNames<Backend> {
  static constexpr std::array<const char*, 2> names{"eigen", "torch"};
};

struct PpoConfig {
  double learning_rate = 5e-4;
  Choice<RateSchedule> lr_schedule = RateSchedule::kConstant;  // linear: learning_rate x (1 - timesteps / budget)
  int n_steps = 0;              // rollout length per copy; 0 = max episode length (paper)
  int batch_size = 64;          // minibatch
  int n_epochs = 10;
  double gamma = 0.99;          // discount
  double gae_lambda = 0.95;     // GAE lambda
  double clip_range = 0.2;      // epsilon of the clipped surrogate
  Choice<RateSchedule> clip_schedule = RateSchedule::kConstant;  // as lr_schedule
  double ent_coef = 0.0;
  double vf_coef = 0.5;
  double max_grad_norm = 0.5;
  double adam_eps = 1e-5;
  double log_std_init = 0.0;
  int hidden = 64;              // the hidden layers' width, actor and critic (unless set apart)
  int actor_layers = 2;         // hidden layers of the actor
  int actor_hidden = 0;         // their width; 0 = hidden
  int critic_layers = 2;
  int critic_hidden = 0;
  std::string activation = "tanh";  // of the hidden layers: "tanh" (paper) or "relu"
  bool normalize_advantage = true;
  Choice<Backend> backend = Backend::kEigen;  // gradients: analytic and fast, or autograd
  bool normalize_obs = false;     // SB3 VecNormalize norm_obs; part of the exported policy
  bool normalize_reward = false;  // SB3 VecNormalize norm_reward (what PPO learns from only)

  int actor_width() const { return actor_hidden > 0 ? actor_hidden : hidden; }
  int critic_width() const { return critic_hidden > 0 ? critic_hidden : hidden; }
};

}  // namespace nlinkrl
