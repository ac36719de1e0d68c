// When a training runs the paper's evaluation (§2.3) after a rollout: the rule of
// eval.trigger, apart from the loop so that it can be checked on constructed rollouts.
//   gate       the paper's text: the rollout's mean reward > lambda_r and the last update's
//              loss < lambda_l;
//   every      mean reward > lambda_r, at most once per trigger_every rollouts;
//   last-step  the authors' training code: the reward of the rollout's last transition (mean
//              over copies) > lambda_r, no loss condition, and at least min_steps_between
//              training steps since the last evaluation.
#pragma once

#include "nlinkrl/eval/eval_config.hpp"

namespace nlinkrl {

// What the rule reads after a rollout.
struct TriggerInput {
  double mean_reward = 0;       // the environment's reward, mean over the rollout
  double last_step_reward = 0;  // ... of its last step, mean over copies
  bool has_loss = false;        // an update has run (its loss is known)
  double last_loss = 0;
  int rollouts = 0;             // rollouts done, this one included
  long timesteps = 0;           // training steps done, this rollout's included
  int last_eval_rollout = 0;    // rollout of the last evaluation; 0: none yet
  long last_eval_timesteps = 0;
};

bool should_evaluate(const GateConfig& config, const TriggerInput& in);

}  // namespace nlinkrl
