#include "nlinkrl/train/evaluation_trigger.hpp"

namespace nlinkrl {

bool should_evaluate(const GateConfig& config, const TriggerInput& in) {
  const bool first = in.last_eval_rollout == 0;
  if (config.trigger == EvalTrigger::kLastStep)
    return in.last_step_reward > config.reward_threshold &&
           (first || in.timesteps - in.last_eval_timesteps >= config.min_steps_between);
  if (!(in.mean_reward > config.reward_threshold)) return false;
  if (config.trigger == EvalTrigger::kEvery) return first || in.rollouts - in.last_eval_rollout >= config.trigger_every;
  return in.has_loss && in.last_loss < config.loss_threshold;
}

}  // namespace nlinkrl
