// One rollout of n_steps x K copies (Stable-Baselines3's RolloutBuffer): observations,
// unclipped actions, rewards, episode starts, values and log-probabilities, then
// generalised advantage estimation (GAE). Plain arrays, step-major: index t * K + k.
#pragma once

#include <cstddef>
#include <vector>

namespace nlinkrl {

class RolloutBuffer {
 public:
  RolloutBuffer(int n_steps, int copies, int obs_dim, int action_dim);

  void clear() { pos_ = 0; }
  bool full() const { return pos_ == n_steps_; }
  int size() const { return n_steps_ * copies_; }
  int n_steps() const { return n_steps_; }
  int copies() const { return copies_; }

  // Row t = current position; the caller fills obs/actions via the pointers, then add().
  float* obs_row() { return &obs_[static_cast<size_t>(pos_) * copies_ * obs_dim_]; }
  float* action_row() { return &actions_[static_cast<size_t>(pos_) * copies_ * action_dim_]; }
  // Rewards, episode starts (1 if the observation begins an episode), values, log-probs;
  // env_rewards: the environment's own when `rewards` are scaled (mean_reward reports them).
  void add(const double* rewards, const unsigned char* episode_starts, const float* values,
           const float* log_probs, const double* env_rewards = nullptr);
  // At a time-limit truncation the episode did not end: r_t += gamma * V(final state).
  void bootstrap_truncation(int t, int copy, double gamma, float final_value);

  // GAE(gamma, lambda) with bootstrapping from the values after the last step;
  // last_dones[k] = 1 if copy k's last step ended its episode.
  void compute_returns_and_advantages(const float* last_values, const unsigned char* last_dones,
                                      double gamma, double gae_lambda);

  const std::vector<float>& obs() const { return obs_; }
  const std::vector<float>& actions() const { return actions_; }
  const std::vector<float>& rewards() const { return rewards_; }
  const std::vector<float>& values() const { return values_; }
  const std::vector<float>& log_probs() const { return log_probs_; }
  const std::vector<float>& advantages() const { return advantages_; }
  const std::vector<float>& returns() const { return returns_; }
  const std::vector<unsigned char>& episode_starts() const { return episode_starts_; }
  double mean_reward() const;  // mean of the environment's rewards over the rollout
  double last_step_reward() const;  // the environment's reward of the last step, mean over copies

 private:
  int n_steps_, copies_, obs_dim_, action_dim_;
  int pos_ = 0;
  std::vector<float> obs_, actions_, rewards_, values_, log_probs_, advantages_, returns_;
  std::vector<double> raw_rewards_;
  std::vector<unsigned char> episode_starts_;
};

}  // namespace nlinkrl
