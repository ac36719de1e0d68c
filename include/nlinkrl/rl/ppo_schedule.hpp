// The learning-rate and clip-range schedules (ppo.lr_schedule, ppo.clip_schedule): "constant",
// or "linear" to zero as Stable-Baselines3 runs one: value x progress_remaining, with
// progress_remaining = 1 - timesteps / budget taken once per update, after its rollout (SB3's
// _update_current_progress_remaining before train()). Timesteps are a counter of the resume
// state and the budget is the config's, so a resumed run schedules as an uninterrupted one
// (a resume that raises the budget raises the rest of the schedule with it).
#pragma once

#include "nlinkrl/rl/ppo_config.hpp"

namespace nlinkrl {

// 1 - timesteps / budget, at least 0: the last rollout may overrun a budget that is not a
// whole number of rollouts, and a negative learning rate would ascend.
double progress_remaining(long timesteps, long budget);

// `initial` under `schedule` ("constant": initial itself, bit for bit; "linear": initial x
// progress_remaining).
double scheduled(double initial, RateSchedule schedule, double progress_remaining);

}  // namespace nlinkrl
