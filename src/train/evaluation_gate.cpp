#include "nlinkrl/train/evaluation_gate.hpp"

#include <chrono>

#include <fmt/format.h>

#include "nlinkrl/train/eval_seeds.hpp"
#include "nlinkrl/train/evaluation_trigger.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

namespace {

EvalProtocol protocol_of(const TrainConfig& config, const PendulumModel& model) {
  EvalProtocol p = EvalProtocol::of(model);
  p.n_test = config.eval.n_test;
  p.n_eval = config.eval.n_eval;
  p.required = config.eval.required;
  p.blowup = config.eval.blowup;
  p.test_error = config.test_error();
  return p;
}

}  // namespace

EvaluationGate::EvaluationGate(const TrainConfig& config, const PendulumModel& model, HardStartPool* hard_starts)
    : config_(static_cast<const GateConfig&>(config.eval)),
      seed_(config.seed),
      steps_per_rollout_(static_cast<long>(config.rollout_steps()) * config.copies),
      model_(model),
      protocol_(protocol_of(config, model)),
      hard_starts_(hard_starts) {}

bool EvaluationGate::after_rollout(double mean_reward, double last_step_reward, RunCounters& counters,
                                   Controller& live) {
  TriggerInput in;
  in.mean_reward = mean_reward;
  in.last_step_reward = last_step_reward;
  in.has_loss = counters.has_loss;
  in.last_loss = counters.last_loss;
  in.rollouts = counters.rollouts;
  in.timesteps = counters.timesteps;
  in.last_eval_rollout = last_rollout_;
  in.last_eval_timesteps = last_rollout_ * steps_per_rollout_;
  if (!should_evaluate(config_, in)) return false;
  last_rollout_ = counters.rollouts;
  evaluate(counters.evaluations++, live);
  counters.success = last_.pass;
  return true;
}

// Evaluation i: the paper's test, stopped at its first failure (the run only needs to know
// whether it passes), then the confirmations of a pass. What passes is the same whichever
// rule triggered it.
void EvaluationGate::evaluate(int i, Controller& live) {
  EvalProtocol gate = protocol_;
  gate.stop_early = true;
  const Eigen::MatrixXd starts = test_initial_states(model_, gate, eval_seed(seed_, i));
  last_ = evaluate_from(model_, live, gate, starts);
  if (hard_starts_) hard_starts_->remember_failures(last_, starts, protocol_.max_test_error);
  confirm_failed_ = 0;
  const auto t0 = std::chrono::steady_clock::now();
  confirm(i, live);
  confirm_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// eval.confirm_sets: further fresh states (in the box of eval.confirm_x_init); the first set
// that fails is the evaluation's result (what the row and summary report). Then, with
// eval.confirm_hard_starts, every state of the pool (its failures are in it already).
void EvaluationGate::confirm(int i, Controller& live) {
  EvalProtocol gate = protocol_;
  gate.stop_early = true;
  EvalProtocol confirm_gate = gate;
  if (config_.confirm_x_init > 0) confirm_gate.x_init = config_.confirm_x_init;
  for (int j = 0; last_.pass && j < config_.confirm_sets; ++j) {
    const Eigen::MatrixXd starts = test_initial_states(model_, confirm_gate, confirm_seed(seed_, i, j));
    EvalResult r = evaluate_from(model_, live, confirm_gate, starts);
    if (hard_starts_) hard_starts_->remember_failures(r, starts, protocol_.max_test_error);
    if (!r.pass) {
      last_ = std::move(r);
      confirm_failed_ = j + 1;
    }
  }
  if (last_.pass && config_.confirm_hard_starts && hard_starts_ && !hard_starts_->empty()) {
    EvalResult on_pool = evaluate_from(model_, live, gate, hard_starts_->states());
    if (!on_pool.pass) {
      last_ = std::move(on_pool);
      confirm_failed_ = config_.confirm_sets + 1;
    }
  }
}

std::string EvaluationGate::describe() const {
  std::string text =
      config_.trigger == EvalTrigger::kEvery
          ? fmt::format(", evaluation every {} rollouts above lambda_r", config_.trigger_every)
      : config_.trigger == EvalTrigger::kLastStep
          ? fmt::format(", evaluation when the last step's reward is above lambda_r (at least {} steps apart)",
                        config_.min_steps_between)
          : std::string();
  return text + (config_.after_update ? ", evaluated after the update" : "");
}

std::string EvaluationGate::result_text() const {
  if (last_.pass)
    return fmt::format(" | eval PASS {}/{}{}", last_.passed, last_.tests,
                       config_.confirm_sets > 0 ? fmt::format(" and {} confirmation sets", config_.confirm_sets) : "");
  const std::string where = confirm_failed_ > config_.confirm_sets ? std::string("hard-start pool: ")
                            : confirm_failed_ > 0 ? fmt::format("confirmation set {}: ", confirm_failed_)
                                                  : std::string();
  return fmt::format(" | eval fail ({}{} of {} failed{})", where, last_.failed, last_.tests,
                     last_.stopped_early ? ", stopped early" : "");
}

void EvaluationGate::fill_row(ProgressRow& row, bool evaluated) const {
  row.evaluated = evaluated;
  row.eval_tests = last_.tests;
  row.eval_passed = last_.stopped_early ? std::string() : std::to_string(last_.passed);
  row.eval_pass = last_.pass;
}

nlohmann::json EvaluationGate::to_json() const {
  return {{"last_rollout", last_rollout_},
          {"last",
           {{"tests", last_.tests}, {"passed", last_.passed}, {"failed", last_.failed}, {"pass", last_.pass},
            {"stopped_early", last_.stopped_early}}}};
}

void EvaluationGate::from_json(const nlohmann::json& j) {
  EvalResult last;
  int rollout = 0;
  try {
    j.at("last_rollout").get_to(rollout);
    const auto& l = j.at("last");
    l.at("tests").get_to(last.tests);
    l.at("passed").get_to(last.passed);
    l.at("failed").get_to(last.failed);
    l.at("pass").get_to(last.pass);
    l.at("stopped_early").get_to(last.stopped_early);
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("resume state has a missing or mistyped gate field: {}", e.what()));
  }
  if (rollout < 0 || last.tests < 0 || last.passed < 0 || last.failed < 0 || last.passed + last.failed > last.tests)
    throw UserError("resume state: the gate's last evaluation is not a possible one");
  last_ = last;
  last_rollout_ = rollout;
  confirm_failed_ = 0;
}

}  // namespace nlinkrl
