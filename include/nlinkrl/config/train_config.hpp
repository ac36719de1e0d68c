// Every hyperparameter and task value of a training, with the defaults of DESIGN.md
// (paper Tables 1-2, otherwise Stable-Baselines3's) documented in one place.
// A TOML file sets any of them ([model], [task], [ppo], [eval], [curriculum], [run]);
// unknown keys and out-of-range values are errors, never silently ignored.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nlinkrl/curriculum/adaptive_curriculum.hpp"
#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/test_error.hpp"

namespace nlinkrl {

struct PpoConfig {
  double learning_rate = 5e-4;  // constant
  int n_steps = 0;              // rollout length per copy; 0 = max episode length (paper)
  int batch_size = 64;          // minibatch
  int n_epochs = 10;
  double gamma = 0.99;          // discount
  double gae_lambda = 0.95;     // GAE lambda
  double clip_range = 0.2;      // epsilon of the clipped surrogate
  double ent_coef = 0.0;
  double vf_coef = 0.5;
  double max_grad_norm = 0.5;
  double adam_eps = 1e-5;
  double log_std_init = 0.0;
  int hidden = 64;              // two hidden tanh layers of this width, actor and critic
  bool normalize_advantage = true;
  std::string backend = "eigen";  // gradients: "eigen" (analytic, fast) or "torch" (autograd)
  bool normalize_obs = false;     // SB3 VecNormalize norm_obs; part of the exported policy
  bool normalize_reward = false;  // SB3 VecNormalize norm_reward (what PPO learns from only)
};

struct EvalConfig {
  double reward_threshold = 0.9;  // lambda_r: rollout mean reward that triggers an evaluation
  double loss_threshold = 0.01;   // lambda_l: last update's loss that triggers an evaluation
  int n_eval = 5000;              // steps per test (100 s)
  int required = 0;               // tests that must pass; 0 = all n_test
  double blowup = 100.0;          // ||[q, qdot]||_inf above this fails a test at once
  std::string test_error = "positions";  // e over positions (paper) or "state" (before 2026-12-16)
  int reeval_sets = 3;            // fresh sets of initial states for the final policy
  // When to evaluate: "gate" (paper: reward > lambda_r and loss < lambda_l) or "every"
  // (reward > lambda_r, at most once per trigger_every rollouts; no loss condition).
  std::string trigger = "gate";
  int trigger_every = 1;
};

struct CurriculumConfig {
  std::string values;             // "1,0.8": one vector decaying to zero at decay_steps
  std::string schedule;           // "1,8@5000;0.5,4@9000": several stages
  long decay_steps = 0;
  std::string function = "exponential";
  double factor = 0.005;          // decay factor of the exponential function
  double damping = 0.1;           // zeta [s]: d_j = zeta * k_j
  bool adaptive = false;          // withdraw assistance on performance (docs/curriculum.md)
  AdaptiveParams adaptive_params; // the adaptive rule's min_step, max_step, floor
  bool enabled() const { return !values.empty() || !schedule.empty(); }
};

struct TrainConfig {
  ModelOptions model;
  TaskParams task;
  PpoConfig ppo;
  EvalConfig eval;
  CurriculumConfig curriculum;
  std::string action = "continuous";  // continuous | discrete
  std::uint64_t seed = 0;
  long max_steps = 0;                 // 0 = task.n_learn
  int copies = 1;                     // environment copies stepped together
  int checkpoint_every = 5;           // rollouts between checkpoints
  int keep_checkpoints = 3;

  // Task defaults for model.links, then the TOML file (if any) on top.
  static TrainConfig defaults(int links);
  static TrainConfig from_toml_file(const std::string& path, int links_override = 0);
  // Layers applied in order over the defaults (a preset, then a config file): a later file's
  // value wins; model.links from the last file that sets it (or links_override).
  static TrainConfig from_toml_files(const std::vector<std::string>& paths, int links_override = 0);
  // The same from TOML text; `origin` names it in error messages.
  static TrainConfig from_toml_string(const std::string& text, const std::string& origin,
                                      int links_override = 0);
  static std::vector<std::string> keys();  // every settable value as "section.key"
  void validate() const;  // throws UserError naming the bad value
  std::string to_toml() const;  // the resolved config, as written to the run dir
  long budget() const { return max_steps > 0 ? max_steps : task.n_learn; }
  int rollout_steps() const { return ppo.n_steps > 0 ? ppo.n_steps : task.max_episode_steps; }
  bool discrete() const { return action == "discrete"; }
  TestError test_error() const { return parse_test_error(eval.test_error, "eval.test_error"); }
};

}  // namespace nlinkrl
