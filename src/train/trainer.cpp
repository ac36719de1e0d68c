#include "nlinkrl/train/trainer.hpp"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <fmt/format.h>

#include "nlinkrl/build_info.hpp"
#include "nlinkrl/curriculum/curriculum_config.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/rl/actor_controller.hpp"
#include "nlinkrl/rl/actor_export.hpp"
#include "nlinkrl/train/attempts.hpp"
#include "nlinkrl/train/curriculum_stage.hpp"
#include "nlinkrl/train/eval_seeds.hpp"
#include "nlinkrl/train/evaluation_gate.hpp"
#include "nlinkrl/train/hard_start_pool.hpp"
#include "nlinkrl/train/normalizers.hpp"
#include "nlinkrl/train/ppo_learner.hpp"
#include "nlinkrl/train/progress_log.hpp"
#include "nlinkrl/train/progress_printer.hpp"
#include "nlinkrl/train/rollout_collector.hpp"
#include "nlinkrl/train/run_checkpoints.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/dir_lock.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// A run that wrote its summary.json after succeeding (not one killed before it could).
bool finished_run(const std::string& run_dir) {
  std::ifstream in(run_dir + "/summary.json");
  if (!in) return false;
  const auto j = nlohmann::json::parse(in, nullptr, false);
  return j.is_object() && j.value("success", false) == true;
}

std::unique_ptr<CurriculumStage> curriculum_of(const TrainConfig& config) {
  auto policy = make_curriculum(config.curriculum, config.model.links);
  return policy ? std::make_unique<CurriculumStage>(std::move(policy)) : nullptr;
}

// One training, in the order of the algorithm (SB3's OnPolicyAlgorithm.learn, CleanRL's loop):
//   while budget left and not passed:
//     collect a rollout; the gate's evaluation and the PPO update (in eval.after_update's
//     order); its progress row; a checkpoint every run.checkpoint_every rollouts
//   then finish(): policy.pt, the fresh test sets, summary.json.
// The components (train/*) own their settings, state and log columns; checkpoints save and
// restore them in a loop (train/run_checkpoints.hpp).
class TrainingRun {
 public:
  TrainingRun(const TrainConfig& config, std::string run_dir, const TrainOptions& options)
      : config_(config),
        run_dir_(std::move(run_dir)),
        printer_(options.quiet),
        model_(config.model, config.task),
        budget_(config.budget()),
        action_name_(config.discrete() ? "discrete" : "continuous"),
        hard_starts_(config.hard_starts, model_.state_dim(), config.seed),
        normalizers_(config.ppo, model_.state_dim(), config.copies),
        learner_(model_.state_dim(), config.ppo, config.discrete(), config.seed),
        curriculum_(curriculum_of(config)),
        collector_(config, normalizers_, hard_starts_.enabled() ? &hard_starts_ : nullptr),
        gate_(config, model_, hard_starts_.enabled() ? &hard_starts_ : nullptr),
        live_(learner_.policy(), model_.task().force_max, normalizers_.obs()),
        checkpoints_(run_dir_, config.keep_checkpoints, static_cast<long>(config.rollout_steps()) * config.copies),
        progress_(run_dir_ + "/progress.csv") {}

  TrainSummary run(bool resume) {
    if (resume) restore();
    else collector_.reset();
    write_file_atomic(run_dir_ + "/config.toml", config_.to_toml());
    printer_.start(model_.links(), action_name_, config_.seed, budget_, config_.copies, start_extras());
    while (counters_.timesteps < budget_ && !counters_.success && !gave_up()) iterate();
    return finish();
  }

 private:
  void iterate() {
    const auto t_rollout = Clock::now();
    const double mean_reward = collector_.collect(learner_.policy(), curriculum_.get(), counters_.timesteps);
    rollout_s_ += seconds_since(t_rollout);
    ++counters_.rollouts;
    // eval.after_update: the authors' loop evaluates the policy that has learnt from this
    // rollout; the paper's text (and the default) the one that collected it.
    bool evaluated = false;
    PpoLosses losses;
    if (config_.eval.after_update) {
      losses = update();
      evaluated = evaluate(mean_reward);
    } else {
      evaluated = evaluate(mean_reward);
      if (!counters_.success) losses = update();
    }
    const bool checkpoint = counters_.rollouts % config_.checkpoint_every == 0 || counters_.success ||
                            counters_.timesteps >= budget_ || gave_up();
    log_row(mean_reward, losses, evaluated, t_rollout, checkpoint);
    if (checkpoint) {
      counters_.wall_s = wall();
      checkpoints_.save(counters_, components(), exported_actor(), meta());
    }
  }

  // run.attempt_patience: this many evaluations have failed (a pass ends the loop first).
  bool gave_up() const { return config_.attempt_patience > 0 && counters_.evaluations >= config_.attempt_patience; }

  bool evaluate(double mean_reward) {
    const auto t_eval = Clock::now();
    const bool evaluated =
        gate_.after_rollout(mean_reward, collector_.buffer().last_step_reward(), counters_, live_);
    eval_s_ += seconds_since(t_eval);
    return evaluated;
  }

  PpoLosses update() {
    const auto t_update = Clock::now();
    const PpoLosses losses = learner_.update(collector_.buffer(), counters_.timesteps, budget_);
    update_s_ += seconds_since(t_update);
    counters_.last_loss = losses.loss;
    counters_.has_loss = true;
    if (curriculum_) curriculum_->end_rollout();
    return losses;
  }

  // progress.csv's row and the progress line; the rate counts the rollout's steps over the
  // whole iteration, evaluation and update included.
  void log_row(double mean_reward, const PpoLosses& losses, bool evaluated, Clock::time_point t_rollout,
               bool durable) {
    ProgressRow row;
    row.rollout = counters_.rollouts;
    row.timesteps = counters_.timesteps;
    row.mean_reward = mean_reward;
    row.losses = losses;
    row.policy_std = fixed::exp(learner_.policy().log_std());
    row.cl_level = curriculum_ ? curriculum_->level(counters_.timesteps) : 0.0;
    row.cl_score = curriculum_ ? curriculum_->score() : 0.0;
    gate_.fill_row(row, evaluated);
    row.wall_s = wall();
    row.steps_per_s = config_.rollout_steps() * config_.copies / std::max(1e-9, seconds_since(t_rollout));
    progress_.append(row, durable);
    printer_.rollout(row, curriculum_ != nullptr, evaluated ? gate_.result_text() : std::string());
  }

  std::string start_extras() const {
    return (curriculum_ ? ", curriculum " + curriculum_->describe() : std::string()) +
           (normalizers_.obs() ? ", observations normalised" : "") +
           (normalizers_.scales_rewards() ? ", rewards scaled" : "") + gate_.describe();
  }

  // The components a checkpoint carries: those this run's config uses.
  std::vector<TrainingComponent*> components() {
    std::vector<TrainingComponent*> out = {&learner_, &collector_, &normalizers_, &gate_};
    if (curriculum_) out.push_back(curriculum_.get());
    if (hard_starts_.enabled()) out.push_back(&hard_starts_);
    return out;
  }

  void restore() {
    const auto saved = checkpoints_.restore(components());
    if (!saved) throw UserError(fmt::format("'{}' has no checkpoint to resume from", run_dir_));
    // The success checkpoint is written before policy.pt, the fresh test sets and summary.json:
    // a run killed in between resumes into that final phase; one with its summary is done.
    if (saved->success && finished_run(run_dir_))
      throw UserError(fmt::format("the run in '{}' already succeeded", run_dir_));
    counters_ = *saved;
    wall_before_ = counters_.wall_s;
    progress_.restore(counters_.rollouts);
  }

  // The policy file's module: raw states in, newtons out, the normaliser (frozen) folded in.
  PolicyModuleSpec exported_actor() const {
    return actor_module(learner_.policy(), model_.task().force_max, normalizers_.obs());
  }

  nlohmann::json meta() const {
    auto m = policy_meta(model_, "ppo", action_name_, gate_.protocol().n_test);
    m["task"]["n_learn"] = config_.n_learn;
    if (normalizers_.obs()) record_obs_normalization(m);
    record_network(m, learner_.policy().shape());
    m["timesteps"] = counters_.timesteps;
    m["seed"] = config_.seed;
    record_test_error(m, config_.test_error());
    m["nlinkrl_version"] = NLINKRL_VERSION;
    return m;
  }

  // The final policy, re-tested on fresh initial states (one pass is not proof).
  TrainSummary finish() {
    // The fresh sets first: they write nothing, so they run while LibTorch's plugin may still
    // be loading for the policy file (a short training would otherwise wait for it).
    TrainSummary out;
    for (int set = 0; set < config_.eval.reeval_sets; ++set) {
      const auto seed = reeval_seed(config_.seed, set);
      const EvalResult r = nlinkrl::evaluate(model_, live_, gate_.protocol(), seed);
      out.reeval.push_back({seed, r.passed, r.tests, r.pass});
    }
    checkpoints_.wait();  // the checkpoints are on disk before policy.pt
    save_policy(run_dir_ + "/policy.pt", exported_actor(), meta());
    out.success = counters_.success;
    out.timesteps = counters_.timesteps;
    out.wall_s = wall();
    out.eval_passed = gate_.last().passed;  // 0 if the last evaluation stopped early
    out.eval_stopped_early = gate_.last().stopped_early;
    out.eval_tests = gate_.protocol().n_test;
    out.test_error = config_.test_error();
    out.evaluations = counters_.evaluations;
    out.seed = config_.seed;
    out.links = model_.links();
    out.action = action_name_;
    out.copies = config_.copies;
    out.curriculum = curriculum_ ? curriculum_->describe() : "none";
    out.rollout_s = rollout_s_;
    out.update_s = update_s_;
    out.eval_s = eval_s_;
    out.confirm_s = gate_.confirm_seconds();
    write_file_atomic(run_dir_ + "/summary.json", out.to_json().dump(2) + "\n");
    printer_.finish(out, run_dir_);
    return out;
  }

  double wall() const { return wall_before_ + seconds_since(t_start_); }

  const TrainConfig& config_;
  const std::string run_dir_;
  const ProgressPrinter printer_;
  const PendulumModel model_;  // the unassisted system (evaluation); the batch adds the springs
  const long budget_;
  const std::string action_name_;
  const Clock::time_point t_start_ = Clock::now();

  // The components, each with its own state.
  HardStartPool hard_starts_;  // run.hard_starts; in use only when enabled
  Normalizers normalizers_;
  PpoLearner learner_;
  std::unique_ptr<CurriculumStage> curriculum_;  // null: no curriculum
  RolloutCollector collector_;
  EvaluationGate gate_;
  ActorController live_;  // the learner's actor as the evaluation's controller
  RunCheckpoints checkpoints_;
  ProgressLog progress_;

  RunCounters counters_;
  double wall_before_ = 0;                            // spent before this session (resume)
  double rollout_s_ = 0, update_s_ = 0, eval_s_ = 0;  // where this session's time went
};

// Creates and locks the run directory for `body`: one training per folder, as one sweep per
// folder (two resumes of one run would both write its checkpoints and progress.csv).
TrainSummary in_run_dir(const std::string& run_dir, const std::function<TrainSummary()>& body) {
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec) throw UserError(fmt::format("cannot create run directory '{}': {}", run_dir, ec.message()));
  const DirectoryLock lock(run_dir, "training");
  // Temporaries of an earlier process of this run killed mid-write (progress.csv.tmp.PID):
  // under the lock nobody else writes here, and their process is gone.
  for (const std::string& d : {run_dir, run_dir + "/checkpoints"}) remove_stale_temporaries(d, ".tmp.", false);
  return body();
}

}  // namespace

TrainSummary train(const TrainConfig& config, const std::string& run_dir, bool resume, const TrainOptions& options) {
  config.validate();
  return in_run_dir(run_dir, [&] {
    if (config.attempts <= 1) return TrainingRun(config, run_dir, options).run(resume);
    // run.attempts: an outer loop of single trainings, each in its own folder.
    return train_attempts(config, run_dir, resume, options, [&](const TrainConfig& one, const std::string& dir, bool go_on) {
      return in_run_dir(dir, [&] { return TrainingRun(one, dir, options).run(go_on); });
    });
  });
}

}  // namespace nlinkrl
