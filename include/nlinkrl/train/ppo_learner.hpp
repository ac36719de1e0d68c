// The learning half of the loop (SB3's PPO.train): the actor-critic, the PPO update with its
// optimiser, and the minibatch order's generator. Its state is the networks, Adam's moments
// and the generator; a diverged update stops the run before any policy file is written.
#pragma once

#include <cstddef>
#include <cstdint>
#include <random>

#include "nlinkrl/rl/actor_critic.hpp"
#include "nlinkrl/rl/ppo.hpp"
#include "nlinkrl/rl/rollout_buffer.hpp"
#include "nlinkrl/train/training_component.hpp"

namespace nlinkrl {

// UserError "training diverged at T timesteps ..." unless the loss and every parameter are
// finite; called after each update, so no policy file is ever written from a diverged network.
void require_finite_training(double loss, const float* params, std::size_t n_params, long timesteps,
                             double learning_rate);

class PpoLearner : public TrainingComponent {
 public:
  PpoLearner(int obs_dim, const PpoConfig& config, bool discrete, std::uint64_t seed);

  ActorCritic& policy() { return policy_; }
  const ActorCritic& policy() const { return policy_; }
  // One update from a full buffer, its schedules at `timesteps` of `budget`; UserError
  // (require_finite_training) if the loss or a parameter is no longer finite.
  PpoLosses update(const RolloutBuffer& buffer, long timesteps, long budget);

  const char* name() const override { return "learner"; }
  // {"params", "adam_m", "adam_v", "adam_steps", "rng_shuffle"}
  nlohmann::json to_json() const override;
  void from_json(const nlohmann::json& j) override;

 private:
  float* params();
  const float* params() const;
  std::size_t n_params() const;

  PpoConfig config_;
  ActorCritic policy_;
  Ppo ppo_;
  std::mt19937_64 rng_shuffle_;
};

}  // namespace nlinkrl
