// Every hyperparameter and task value of a training: the composite of the components' own
// config structs (ModelOptions, TaskParams, PpoConfig, EvalConfig, CurriculumConfig), whose
// defaults (DESIGN.md: paper Tables 1-2, otherwise Stable-Baselines3's) each component owns.
// A TOML file sets any of them ([model], [task], [ppo], [eval], [curriculum], [run]);
// unknown keys and out-of-range values are errors, never silently ignored.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nlinkrl/curriculum/curriculum_config.hpp"
#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/eval_config.hpp"
#include "nlinkrl/eval/test_error.hpp"
#include "nlinkrl/rl/ppo_config.hpp"

namespace nlinkrl {

// The action space (paper 2.2): a Gaussian force in [-f_cart, f_cart], or the two forces +-f_cart.
enum class Action { kContinuous, kDiscrete };
template <>
struct ChoiceNames<Action> {
  static constexpr std::array<const char*, 2> names{"continuous", "discrete"};
};

struct TrainConfig {
  ModelOptions model;
  TaskParams task;
  PpoConfig ppo;
  EvalConfig eval;
  CurriculumConfig curriculum;
  Choice<Action> action = Action::kContinuous;
  std::uint64_t seed = 0;
  long n_learn = 80000;               // the task's training budget [timesteps] ([task] n_learn; per N:
                                      // default_n_learn)
  long max_steps = 0;                 // 0 = n_learn
  int copies = 1;                     // environment copies stepped together
  double train_x_init = 0;            // training episodes start uniform in +-train_x_init; 0 = task.x_init
                                      // (the paper's: training and tests from one range)
  double hard_starts = 0;             // share of training episodes started from failed test starts
  int attempts = 1;                   // trainings from fresh seeds until one passes (train/attempts.hpp)
  int attempt_patience = 0;           // a training stops after this many failed evaluations (0: never)
  int checkpoint_every = 5;           // rollouts between checkpoints
  int keep_checkpoints = 3;

  // Task defaults for model.links, then the TOML file (if any) on top.
  static TrainConfig defaults(int links);
  // n_learn of DESIGN's task table: 80 000, 150 000, 350 000 from 3 links on.
  static long default_n_learn(int links);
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
  long budget() const { return max_steps > 0 ? max_steps : n_learn; }
  int rollout_steps() const { return ppo.n_steps > 0 ? ppo.n_steps : task.max_episode_steps; }
  bool discrete() const { return action == Action::kDiscrete; }
  // The task the training copies run: the task, with train_x_init as its reset range if set.
  TaskParams training_task() const;
  TestError test_error() const { return eval.test_error; }
};

}  // namespace nlinkrl
