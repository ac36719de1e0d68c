// The performance signal the adaptive curriculum reacts to: the rollout's mean per-step
// reward (Eq. 1) with every step an episode lost by terminating early counted as reward 0,
// i.e. sum of rewards / (steps + steps lost to early terminations). A full-length episode
// near the upright scores ~1, a policy that falls after 30 of 1280 steps ~0.02.
//
// Why not the plain mean per-step reward: a falling policy keeps being reset near the
// upright, so its plain mean stays high (measured without springs, zero force: 0.79 for
// 1 link, 0.86 for 2, 0.94 for 3 links) and cannot tell falling from balancing; this score
// gives 0.03, 0.02, 0.01 for the same runs and >= 0.97 when springs hold the links
// (docs/curriculum.md, "Adaptive curriculum").
#pragma once

#include "nlinkrl/env/pendulum_batch.hpp"

namespace nlinkrl {

class RolloutScore {
 public:
  // Call after PendulumBatch::step() and BEFORE reset_done() (it reads episode_steps()).
  void add(const PendulumBatch& batch);
  // One copy's step: its reward, whether it terminated, its episode length so far.
  void add(double reward, bool terminated, int episode_steps, int max_episode_steps);

  double value() const { return weight_ > 0 ? sum_ / weight_ : 0.0; }
  long steps() const { return steps_; }  // env steps added (all copies)
  void clear() { sum_ = weight_ = 0; steps_ = 0; }

 private:
  double sum_ = 0, weight_ = 0;
  long steps_ = 0;
};

}  // namespace nlinkrl
