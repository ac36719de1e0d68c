// The evaluation gate and protocol of paper 2.3 ([eval] in a config file); the protocol's
// defaults are EvalProtocol's.
#pragma once

#include <array>
#include <string>

#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/eval/test_error.hpp"

namespace nlinkrl {

enum class EvalTrigger { kGate, kEvery, kLastStep };
template <>
struct ChoiceNames<EvalTrigger> {
  static constexpr std::array<const char*, 3> names{"gate", "every", "last-step"};
};

// The training gate's settings (train/evaluation_gate): when a training runs the evaluation,
// and what a pass must also hold on. [eval] in a config file, as the protocol's below.
struct GateConfig {
  double reward_threshold = 0.9;  // lambda_r: rollout mean reward that triggers an evaluation
  double loss_threshold = 0.01;   // lambda_l: last update's loss that triggers an evaluation
  // A passed evaluation must also pass this many further sets of fresh initial states
  // before the run stops (0: the paper, one pass is success). Their states are drawn apart
  // from the evaluation's and the final re-evaluation's, so reeval stays unseen.
  int confirm_sets = 0;
  // ... and every state of the run's hard-start pool (run.hard_starts): the states earlier
  // policies failed from, where a lucky pass is most likely to be caught.
  bool confirm_hard_starts = false;
  // The confirmation sets' initial states are uniform in +-confirm_x_init (0: the task's
  // x_init). A wider box is a safety margin: a policy that falls from a few starts in 1000 of
  // the tests' box falls from many more just outside it, so the sets catch it more often.
  double confirm_x_init = 0;
  // When to evaluate (train/evaluation_trigger.hpp): "gate" (paper: reward > lambda_r and
  // loss < lambda_l), "every" (reward > lambda_r, at most once per trigger_every rollouts; no
  // loss condition) or "last-step" (the authors' code: the reward of the rollout's last
  // transition > lambda_r, at least min_steps_between training steps since the last one).
  Choice<EvalTrigger> trigger = EvalTrigger::kGate;
  int trigger_every = 1;
  long min_steps_between = 1000;
  // Evaluate after the rollout's PPO update instead of before it: the authors' loop calls
  // model.learn() for one rollout (collect, then train) and evaluates the updated policy.
  bool after_update = false;
};

// The protocol of paper 2.3 (the evaluation itself; its defaults are EvalProtocol's) and the
// final fresh sets, with the gate's settings.
struct EvalConfig : GateConfig {
  int n_test = EvalProtocol{}.n_test;    // tests per evaluation (config key [task] n_test; per N:
                                         // EvalProtocol::default_n_test)
  int n_eval = EvalProtocol{}.n_eval;    // steps per test (100 s)
  int required = EvalProtocol{}.required;  // tests that must pass; 0 = all n_test
  double blowup = EvalProtocol{}.blowup;   // ||[q, qdot]||_inf above this fails a test at once
  Choice<TestError> test_error = TestError::kPositions;  // e over positions (paper), state or cart and last link
  int reeval_sets = 3;            // fresh sets of initial states for the final policy
};

}  // namespace nlinkrl
