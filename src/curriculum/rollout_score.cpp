#include "nlinkrl/curriculum/rollout_score.hpp"

#include <algorithm>

namespace nlinkrl {

void RolloutScore::add(double reward, bool terminated, int episode_steps, int max_episode_steps) {
  sum_ += reward;
  weight_ += 1.0;
  ++steps_;
  // The steps the episode would still have had count as zero reward.
  if (terminated) weight_ += std::max(0, max_episode_steps - episode_steps);
}

void RolloutScore::add(const PendulumBatch& batch) {
  const int max_len = batch.model().task().max_episode_steps;
  for (int k = 0; k < batch.copies(); ++k)
    add(batch.rewards()[k], batch.terminated()[k] != 0, batch.episode_steps()[k], max_len);
}

}  // namespace nlinkrl
