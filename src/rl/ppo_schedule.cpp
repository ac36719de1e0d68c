#include "nlinkrl/rl/ppo_schedule.hpp"

#include <algorithm>

namespace nlinkrl {

double progress_remaining(long timesteps, long budget) {
  return std::max(0.0, 1.0 - static_cast<double>(timesteps) / static_cast<double>(budget));
}

double scheduled(double initial, RateSchedule schedule, double progress_remaining) {
  return schedule == RateSchedule::kLinear ? initial * progress_remaining : initial;
}

}  // namespace nlinkrl
