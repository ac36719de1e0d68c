// One row of a run's progress.csv per rollout: the header and the row format defined together.
#pragma once

#include <string>

#include "nlinkrl/rl/ppo.hpp"

namespace nlinkrl {

struct ProgressRow {
  int rollout = 0;
  long timesteps = 0;
  double mean_reward = 0;
  PpoLosses losses;     // zeros on the rollout whose evaluation passed (no update follows)
  double policy_std = 0;  // exp(log_std) of the Gaussian head
  double cl_level = 0;  // 0 without a curriculum
  double cl_score = 0;
  // The evaluation after this rollout, if the gate opened: tests, passed ("" when it stopped
  // at its first failed test: how many would have passed is not known), pass.
  bool evaluated = false;
  int eval_tests = 0;
  std::string eval_passed;
  bool eval_pass = false;
  double wall_s = 0;
  double steps_per_s = 0;

  static const char* header();
  std::string csv() const;
};

}  // namespace nlinkrl
