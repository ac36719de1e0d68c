// The evaluation gate after each rollout (paper 2.3-2.4): eval.trigger decides whether to
// evaluate (train/evaluation_trigger.hpp); the live policy then takes the paper's test, and a
// pass stands only if it also holds on eval.confirm_sets fresh sets and, with
// eval.confirm_hard_starts, on every state of the hard-start pool. Failed tests' starts go to
// the pool. The last evaluation is part of its state, so a resumed run reports what an
// uninterrupted one does even when it evaluates no more.
#pragma once

#include <cstdint>
#include <string>

#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/train/hard_start_pool.hpp"
#include "nlinkrl/train/progress_row.hpp"
#include "nlinkrl/train/training_component.hpp"

namespace nlinkrl {

class EvaluationGate : public TrainingComponent {
 public:
  // model: the unassisted system; hard_starts: null when run.hard_starts is off. Both outlive the gate.
  EvaluationGate(const TrainConfig& config, const PendulumModel& model, HardStartPool* hard_starts);

  // After a rollout: evaluates `live` if eval.trigger opens on the rollout's (unscaled)
  // rewards and the counters; counts the evaluation and sets counters.success to its result.
  bool after_rollout(double mean_reward, double last_step_reward, RunCounters& counters, Controller& live);

  const EvalProtocol& protocol() const { return protocol_; }  // the paper's test (no early stop)
  const EvalResult& last() const { return last_; }
  std::string describe() const;     // the start line's words for a trigger other than the paper's gate
  std::string result_text() const;  // " | eval PASS 50/50 ..." for the progress line
  void fill_row(ProgressRow& row, bool evaluated) const;  // the eval_* columns
  double confirm_seconds() const { return confirm_s_; }   // this session's time in confirm()

  const char* name() const override { return "gate"; }
  // {"last_rollout", "last": {"tests", "passed", "failed", "pass", "stopped_early"}}
  nlohmann::json to_json() const override;
  void from_json(const nlohmann::json& j) override;

 private:
  void evaluate(int index, Controller& live);
  void confirm(int index, Controller& live);

  const GateConfig config_;
  const std::uint64_t seed_;
  const long steps_per_rollout_;
  const PendulumModel& model_;
  const EvalProtocol protocol_;
  HardStartPool* hard_starts_;
  EvalResult last_;
  int last_rollout_ = 0;    // rollout of the last evaluation (0: none), for the trigger's spacing
  int confirm_failed_ = 0;  // 1-based confirmation set that failed the last evaluation; 0 none
  double confirm_s_ = 0;
};

}  // namespace nlinkrl
