#include "nlinkrl/rl/rollout_buffer.hpp"

namespace nlinkrl {

RolloutBuffer::RolloutBuffer(int n_steps, int copies, int obs_dim, int action_dim)
    : n_steps_(n_steps), copies_(copies), obs_dim_(obs_dim), action_dim_(action_dim) {
  const size_t n = static_cast<size_t>(n_steps) * copies;
  obs_.resize(n * obs_dim);
  actions_.resize(n * action_dim);
  rewards_.resize(n);
  raw_rewards_.resize(n);
  values_.resize(n);
  log_probs_.resize(n);
  advantages_.resize(n);
  returns_.resize(n);
  episode_starts_.resize(n);
}

void RolloutBuffer::add(const double* rewards, const unsigned char* episode_starts, const float* values,
                        const float* log_probs, const double* env_rewards) {
  if (env_rewards == nullptr) env_rewards = rewards;
  const size_t base = static_cast<size_t>(pos_) * copies_;
  for (int k = 0; k < copies_; ++k) {
    rewards_[base + k] = static_cast<float>(rewards[k]);
    raw_rewards_[base + k] = env_rewards[k];
    episode_starts_[base + k] = episode_starts[k];
    values_[base + k] = values[k];
    log_probs_[base + k] = log_probs[k];
  }
  ++pos_;
}

void RolloutBuffer::bootstrap_truncation(int t, int copy, double gamma, float final_value) {
  rewards_[static_cast<size_t>(t) * copies_ + copy] += static_cast<float>(gamma * final_value);
}

void RolloutBuffer::compute_returns_and_advantages(const float* last_values, const unsigned char* last_dones,
                                                   double gamma, double gae_lambda) {
  // delta_t = r_t + gamma V(s_{t+1}) (1 - done_t) - V(s_t);  A_t = delta_t + gamma lambda (1 - done_t) A_{t+1}
  for (int k = 0; k < copies_; ++k) {
    double gae = 0;
    for (int t = n_steps_ - 1; t >= 0; --t) {
      const size_t i = static_cast<size_t>(t) * copies_ + k;
      double next_non_terminal, next_value;
      if (t == n_steps_ - 1) {
        next_non_terminal = 1.0 - last_dones[k];
        next_value = last_values[k];
      } else {
        const size_t next = i + copies_;
        next_non_terminal = 1.0 - episode_starts_[next];
        next_value = values_[next];
      }
      const double delta = rewards_[i] + gamma * next_value * next_non_terminal - values_[i];
      gae = delta + gamma * gae_lambda * next_non_terminal * gae;
      advantages_[i] = static_cast<float>(gae);
      returns_[i] = static_cast<float>(gae + values_[i]);
    }
  }
}

double RolloutBuffer::last_step_reward() const {
  if (pos_ == 0) return 0.0;
  double sum = 0;
  const size_t base = static_cast<size_t>(pos_ - 1) * copies_;
  for (int k = 0; k < copies_; ++k) sum += raw_rewards_[base + k];
  return sum / copies_;
}

double RolloutBuffer::mean_reward() const {
  double sum = 0;
  for (size_t i = 0; i < static_cast<size_t>(pos_) * copies_; ++i) sum += raw_rewards_[i];
  return pos_ > 0 ? sum / (static_cast<double>(pos_) * copies_) : 0.0;
}

}  // namespace nlinkrl
