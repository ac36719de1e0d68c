// The acting half of the loop (SB3's collect_rollouts): n_steps steps of all K copies with the
// current policy into the rollout buffer, then the returns and advantages. It owns the
// training batch (the task with the curriculum's springs), the action sampler's generator and
// the episode bookkeeping; the normalisers, the curriculum and the hard-start pool are the
// loop's and are used here at the points SB3 uses them.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/rl/actor_critic.hpp"
#include "nlinkrl/rl/rollout_buffer.hpp"
#include "nlinkrl/train/curriculum_stage.hpp"
#include "nlinkrl/train/hard_start_pool.hpp"
#include "nlinkrl/train/normalizers.hpp"
#include "nlinkrl/train/training_component.hpp"

namespace nlinkrl {

class RolloutCollector : public TrainingComponent {
 public:
  // normalizers and hard_starts (null: run.hard_starts off) outlive the collector.
  RolloutCollector(const TrainConfig& config, Normalizers& normalizers, HardStartPool* hard_starts);

  // A new run: every copy reset, the first observations counted (SB3's VecNormalize.reset()).
  void reset();
  // One rollout; `timesteps` advances by K per step (the curriculum follows it). Returns the
  // rollout's mean (environment) reward.
  double collect(const ActorCritic& policy, CurriculumStage* curriculum, long& timesteps);
  const RolloutBuffer& buffer() const { return buffer_; }

  const char* name() const override { return "collector"; }
  // {"rng_policy", "rng_env", "env_states", "episode_steps", "episode_starts"}
  nlohmann::json to_json() const override;
  void from_json(const nlohmann::json& j) override;

 private:
  void count_observations();
  void observe();
  void sample_actions(const ActorCritic& policy, float* act);
  void bootstrap_truncations(const ActorCritic& policy, int t);

  const int K_, D_, n_steps_;
  const double f_max_, gamma_, gae_lambda_;
  Normalizers& normalizers_;
  HardStartPool* hard_starts_;
  PendulumBatch envs_;
  RolloutBuffer buffer_;
  std::mt19937_64 rng_policy_;
  std::vector<std::uint8_t> episode_starts_, dones_;

  // Scratch, allocated once.
  Eigen::MatrixXf obs_, out_;
  Eigen::VectorXf values_, final_values_;
  std::vector<float> log_probs_;
  std::vector<double> forces_, scaled_rewards_;
  struct Truncated {
    int copy;
    Eigen::MatrixXf final_obs;  // D x 1
  };
  std::vector<Truncated> truncated_;
};

}  // namespace nlinkrl
