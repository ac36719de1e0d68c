#include "nlinkrl/train/trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>

#include <fmt/format.h>

#include "nlinkrl/build_info.hpp"
#include "nlinkrl/curriculum/adaptive_curriculum.hpp"
#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/curriculum/decay.hpp"
#include "nlinkrl/curriculum/rollout_score.hpp"
#include "nlinkrl/curriculum/schedule.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/rl/action_head.hpp"
#include "nlinkrl/rl/actor_controller.hpp"
#include "nlinkrl/rl/actor_critic.hpp"
#include "nlinkrl/rl/actor_export.hpp"
#include "nlinkrl/rl/obs_normalizer.hpp"
#include "nlinkrl/rl/ppo.hpp"
#include "nlinkrl/rl/ppo_schedule.hpp"
#include "nlinkrl/rl/reward_scaler.hpp"
#include "nlinkrl/train/attempts.hpp"
#include "nlinkrl/train/eval_seeds.hpp"
#include "nlinkrl/train/evaluation_trigger.hpp"
#include "nlinkrl/train/progress_row.hpp"
#include "nlinkrl/rl/rollout_buffer.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/dir_lock.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_math.hpp"
#include "nlinkrl/util/parse.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {
namespace fs = std::filesystem;

namespace {

template <class Rng>
std::string rng_text(const Rng& r) {
  std::ostringstream s;
  s << r;
  return s.str();
}

template <class Rng>
void rng_restore(Rng& r, const std::string& text) {
  std::istringstream s(text);
  s >> r;
  if (!s) throw UserError("resume state: corrupt random-generator state");
}

// A run that wrote its summary.json after succeeding (not one killed before it could).
bool finished_run(const std::string& run_dir) {
  std::ifstream in(run_dir + "/summary.json");
  if (!in) return false;
  const auto j = nlohmann::json::parse(in, nullptr, false);
  return j.is_object() && j.value("success", false) == true;
}

// The cells of the last progress row that records an evaluation (its eval_pass column, 14, is
// set); empty when no row does.
std::vector<std::string> last_evaluated_row(const std::vector<std::string>& rows) {
  for (auto r = rows.rbegin(); r != rows.rend(); ++r) {
    std::vector<std::string> cells;
    std::stringstream s(*r);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (cells.size() >= 15 && !cells[14].empty()) return cells;
  }
  return {};
}

int row_int(const std::vector<std::string>& cells, int column) {
  try {
    return std::stoi(cells[column]);
  } catch (const std::exception&) {
    std::string row;
    for (const auto& c : cells) row += (row.empty() ? "" : ",") + c;
    throw UserError(fmt::format("progress.csv row '{}' is damaged", row));
  }
}

// The last evaluation recorded in progress rows (eval_tests, eval_passed, eval_pass columns;
// eval_passed empty when it stopped early), so a resumed run reports what an uninterrupted one
// does even when it evaluates no more.
EvalResult last_evaluation(const std::vector<std::string>& rows) {
  EvalResult e;
  const auto cells = last_evaluated_row(rows);
  if (cells.empty()) return e;
  e.tests = row_int(cells, 12);
  e.stopped_early = cells[13].empty();
  e.passed = e.stopped_early ? 0 : row_int(cells, 13);
  e.pass = cells[14] == "1";
  return e;
}

// The rollout of the last evaluation in progress rows (0: none), for the "every" and
// "last-step" triggers.
int last_evaluated_rollout(const std::vector<std::string>& rows) {
  const auto cells = last_evaluated_row(rows);
  return cells.empty() ? 0 : row_int(cells, 0);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

// A training whose loss or parameters are no longer finite cannot recover: stop with the
// inputs most likely to blame, before any policy file is written from it.
void require_finite_training(double loss, const float* params, std::size_t n_params, long timesteps,
                             double learning_rate) {
  const bool params_ok = std::all_of(params, params + n_params, [](float x) { return std::isfinite(x); });
  if (std::isfinite(loss) && params_ok) return;
  throw UserError(fmt::format("training diverged at {} timesteps: the {} not finite (ppo.learning_rate = {:g}; "
                              "check it, the curriculum values and the model); no policy written",
                              timesteps, params_ok ? "loss is" : "network parameters are", learning_rate));
}

namespace {

// One training run, in the order of the algorithm (SB3's OnPolicyAlgorithm.learn):
//   while budget left and not passed: collect_rollout(); maybe_evaluate(); update();
//                                     log_row(); checkpoint()
// then finish(): the final policy and its fresh test sets. restore() and snapshot() are the
// two directions of one serialisable state (ResumeState).
class TrainingRun {
 public:
  TrainingRun(const TrainConfig& config, std::string run_dir, const TrainOptions& options)
      : config_(config),
        run_dir_(std::move(run_dir)),
        options_(options),
        model_(config.model, config.task),
        K_(config.copies),
        D_(model_.state_dim()),
        n_steps_(config.rollout_steps()),
        f_max_(model_.task().force_max),
        budget_(config.budget()),
        action_name_(config.discrete() ? "discrete" : "continuous"),
        envs_(PendulumModel(config.model, config.training_task()), K_, config.seed),
        policy_(D_, NetworkShape::of(config.ppo), config.discrete(), config.ppo.log_std_init, config.seed),
        ppo_(policy_, config.ppo),
        buffer_(n_steps_, K_, D_, 1),
        curriculum_(make_curriculum(config.curriculum, model_.links())),
        obs_norm_(config.ppo.normalize_obs ? std::optional<ObsNormalizer>(D_) : std::nullopt),
        reward_scaler_(config.ppo.normalize_reward ? std::optional<RewardScaler>(std::in_place, K_, config.ppo.gamma)
                                                   : std::nullopt),
        rng_policy_(random_stream(config.seed, 1)),
        rng_shuffle_(random_stream(config.seed, 2)),
        rng_hard_(random_stream(config.seed, 3)),
        checkpoints_(run_dir_, config.keep_checkpoints),
        protocol_(protocol_of(config, model_)),
        live_(policy_, f_max_, normalizer()),
        episode_starts_(K_, 1),
        dones_(K_),
        obs_(D_, K_),
        values_(K_),
        log_probs_(K_),
        forces_(K_),
        scaled_rewards_(K_) {}

  TrainSummary run(bool resume) {
    if (resume) {
      restore();
    } else {
      envs_.reset_all();
      count_observations();  // SB3's VecNormalize.reset() counts the first observations
    }
    write_file_atomic(run_dir_ + "/config.toml", config_.to_toml());
    if (!options_.quiet)
      fmt::print("nlinkrl train: {} links, {} actions, seed {}, budget {} timesteps, {} cop{}{}{}\n", model_.links(),
                 action_name_, config_.seed, budget_, K_, K_ == 1 ? "y" : "ies",
                 curriculum_ ? ", curriculum " + curriculum_->describe() : "",
                 std::string(obs_norm_ ? ", observations normalised" : "") +
                     (reward_scaler_ ? ", rewards scaled" : "") +
                     trigger_text());
    while (loop_.timesteps < budget_ && !loop_.success) {
      const auto t_rollout = std::chrono::steady_clock::now();
      const double mean_reward = collect_rollout();
      rollout_s_ += seconds_since(t_rollout);
      ++loop_.rollouts;
      // eval.after_update: the authors' loop evaluates the policy that has learnt from this
      // rollout; the paper's text (and the default) the one that collected it.
      bool evaluated = false;
      PpoLosses losses;
      if (config_.eval.after_update) {
        losses = update();
        evaluated = maybe_evaluate(mean_reward);
      } else {
        evaluated = maybe_evaluate(mean_reward);
        if (!loop_.success) losses = update();
      }
      log_row(mean_reward, losses, evaluated, t_rollout);
      if (loop_.rollouts % config_.checkpoint_every == 0 || loop_.success || loop_.timesteps >= budget_) {
        loop_.wall_s = wall();
        checkpoints_.save(snapshot(), exported_actor(), meta());
      }
    }
    return finish();
  }

 private:
  // The live loop state: the counters a checkpoint carries, and the "every" trigger's clock
  // (on resume: from progress.csv).
  struct LoopState : RunCounters {
    int last_eval_rollout = 0;
  };

  static EvalProtocol protocol_of(const TrainConfig& config, const PendulumModel& model) {
    EvalProtocol p = EvalProtocol::of(model);
    p.n_test = config.eval.n_test;
    p.n_eval = config.eval.n_eval;
    p.required = config.eval.required;
    p.blowup = config.eval.blowup;
    p.test_error = config.test_error();
    return p;
  }

  double wall() const { return wall_before_ + seconds_since(t_start_); }

  const ObsNormalizer* normalizer() const { return obs_norm_ ? &*obs_norm_ : nullptr; }
  // The policy file's module: raw states in, newtons out, the normaliser (frozen) folded in.
  PolicyModuleSpec exported_actor() const { return actor_module(policy_, f_max_, normalizer()); }

  // The observations the envs now show, counted by the normaliser (SB3: every observation a
  // step or reset returns, before it is normalised).
  void count_observations() {
    if (!obs_norm_) return;
    obs_ = envs_.states().transpose().cast<float>();
    obs_norm_->update(obs_);
  }

  // The network's input: the states as float, normalised with the statistics as they are.
  void observe() {
    obs_ = envs_.states().transpose().cast<float>();
    if (obs_norm_) obs_norm_->normalize(obs_);
  }

  // n_steps steps of all K copies into the buffer; the returns and advantages; the mean reward.
  double collect_rollout() {
    buffer_.clear();
    score_.clear();
    for (int t = 0; t < n_steps_; ++t) {
      // Once finished the coefficients stay exactly zero: hand them over once, then the
      // batch runs the unassisted system with no per-step curriculum cost at all.
      if (curriculum_ && !springs_off_) {
        curriculum_->apply(loop_.timesteps, envs_, springs_);
        springs_off_ = curriculum_->finished(loop_.timesteps);
      }
      // Observation = state (normalised if configured); one actor and one critic call for the batch.
      observe();
      float* obs_row = buffer_.obs_row();
      for (int k = 0; k < K_; ++k)
        for (int i = 0; i < D_; ++i) obs_row[k * D_ + i] = obs_(i, k);
      policy_.actor_forward(obs_, out_);
      policy_.critic_forward(obs_, values_);
      sample_actions(buffer_.action_row());
      envs_.step(forces_.data());
      if (curriculum_) score_.add(envs_);
      for (int k = 0; k < K_; ++k) dones_[k] = envs_.terminated()[k] || envs_.truncated()[k];
      // PPO learns from the scaled rewards; the buffer's mean reward stays the environment's.
      const double* rewards = envs_.rewards().data();
      if (reward_scaler_) {
        reward_scaler_->scale(rewards, dones_.data(), scaled_rewards_.data());
        rewards = scaled_rewards_.data();
      }
      buffer_.add(rewards, episode_starts_.data(), values_.data(), log_probs_.data(), envs_.rewards().data());
      // Time-limit truncation is not a terminal state: bootstrap with V(final state). The
      // final states are kept before the reset; SB3 normalises them after counting the
      // observations that follow (the reset copies' first states).
      truncated_.clear();
      for (int k = 0; k < K_; ++k)
        if (envs_.truncated()[k]) truncated_.push_back({k, envs_.states().row(k).transpose().cast<float>()});
      for (int k = 0; k < K_; ++k) episode_starts_[k] = dones_[k];
      envs_.reset_done();
      replay_hard_starts();
      count_observations();
      for (auto& [k, final_obs] : truncated_) {
        if (obs_norm_) obs_norm_->normalize(final_obs);
        policy_.critic_forward(final_obs, final_values_);
        buffer_.bootstrap_truncation(t, k, config_.ppo.gamma, final_values_[0]);
      }
      loop_.timesteps += K_;
    }
    observe();
    policy_.critic_forward(obs_, values_);
    buffer_.compute_returns_and_advantages(values_.data(), episode_starts_.data(), config_.ppo.gamma,
                                           config_.ppo.gae_lambda);
    return buffer_.mean_reward();
  }

  // One action per copy from the head on the actor's output: the buffer keeps the action and
  // its log-probability, the env gets the force.
  void sample_actions(float* act) {
    const GaussianHead gauss(policy_.log_std());
    for (int k = 0; k < K_; ++k) {
      if (policy_.discrete()) {
        const TwoWayHead head(out_(0, k), out_(1, k));
        const int a = head.sample(uniform01(rng_policy_));
        act[k] = static_cast<float>(a);
        log_probs_[k] = head.log_prob(a);
        forces_[k] = TwoWayHead::force(a, f_max_);
      } else {
        const float a = gauss.sample(out_(0, k), standard_normal(rng_policy_));
        act[k] = a;  // the buffer keeps the unclipped sample; only the env sees the clip
        log_probs_[k] = gauss.log_prob(gauss.z(a, out_(0, k)));
        forces_[k] = GaussianHead::force(a, f_max_);
      }
    }
  }

  // run.hard_starts: the initial states of an evaluation's failed tests into the pool. A test
  // stopped early by a failure elsewhere is not known to fail: it is left out.
  void remember_failed_starts(const EvalResult& r, const Eigen::MatrixXd& starts) {
    if (config_.hard_starts <= 0 || r.pass) return;
    for (int t = 0; t < r.tests; ++t) {
      const double e = r.errors[t];
      if (std::isnan(e) || e < protocol_.max_test_error) continue;
      const std::size_t slot = hard_pool_.size() < static_cast<std::size_t>(kHardStartPool) * D_
                                   ? hard_pool_.size() / D_
                                   : static_cast<std::size_t>(hard_next_);
      if (slot * D_ == hard_pool_.size()) hard_pool_.resize(hard_pool_.size() + D_);
      else hard_next_ = (hard_next_ + 1) % kHardStartPool;
      for (int i = 0; i < D_; ++i) hard_pool_[slot * D_ + i] = starts(t, i);
    }
  }

  // run.hard_starts: each copy that was just reset starts, with that probability, from a state
  // of the pool instead (the batch's own draw is made either way, so its stream is unchanged).
  void replay_hard_starts() {
    if (config_.hard_starts <= 0 || hard_pool_.empty()) return;
    const std::uint64_t n = hard_pool_.size() / D_;
    for (int k = 0; k < K_; ++k) {
      if (!dones_[k] || !(uniform01(rng_hard_) < config_.hard_starts)) continue;
      const std::uint64_t pick = uniform_index(rng_hard_, n);
      for (int i = 0; i < D_; ++i) envs_.states()(k, i) = hard_pool_[pick * D_ + i];
    }
  }

  // The start line's words for a trigger other than the paper's gate.
  std::string trigger_text() const {
    const auto& e = config_.eval;
    std::string text = e.trigger == "every" ? fmt::format(", evaluation every {} rollouts above lambda_r", e.trigger_every)
                       : e.trigger == "last-step"
                           ? fmt::format(", evaluation when the last step's reward is above lambda_r (at least {} "
                                         "steps apart)", e.min_steps_between)
                           : std::string();
    return text + (e.after_update ? ", evaluated after the update" : "");
  }

  // eval.trigger (train/evaluation_trigger.hpp) on the rollout's (unscaled) rewards and the
  // last loss. What passes is the same whichever rule triggers the evaluation.
  bool maybe_evaluate(double mean_reward) {
    TriggerInput in;
    in.mean_reward = mean_reward;
    in.last_step_reward = buffer_.last_step_reward();
    in.has_loss = loop_.has_loss;
    in.last_loss = loop_.last_loss;
    in.rollouts = loop_.rollouts;
    in.timesteps = loop_.timesteps;
    in.last_eval_rollout = loop_.last_eval_rollout;
    in.last_eval_timesteps = static_cast<long>(loop_.last_eval_rollout) * n_steps_ * K_;
    if (!should_evaluate(config_.eval, in)) return false;
    loop_.last_eval_rollout = loop_.rollouts;
    EvalProtocol gate = protocol_;
    gate.stop_early = true;  // the run only needs to know whether it passes
    const auto t_eval = std::chrono::steady_clock::now();
    const int i = loop_.evaluations++;
    const Eigen::MatrixXd starts = test_initial_states(model_, gate, eval_seed(config_.seed, i));
    last_eval_ = evaluate_from(model_, live_, gate, starts);
    remember_failed_starts(last_eval_, starts);
    confirm_failed_ = 0;
    // eval.confirm_sets: a pass stands only if it holds on further fresh states (in the box
    // of eval.confirm_x_init); the first set that fails is the evaluation's result (what the
    // row and summary report).
    EvalProtocol confirm_gate = gate;
    if (config_.eval.confirm_x_init > 0) confirm_gate.x_init = config_.eval.confirm_x_init;
    for (int j = 0; last_eval_.pass && j < config_.eval.confirm_sets; ++j) {
      const Eigen::MatrixXd confirm_starts =
          test_initial_states(model_, confirm_gate, confirm_seed(config_.seed, i, j));
      EvalResult confirm = evaluate_from(model_, live_, confirm_gate, confirm_starts);
      remember_failed_starts(confirm, confirm_starts);
      if (!confirm.pass) {
        last_eval_ = std::move(confirm);
        confirm_failed_ = j + 1;
      }
    }
    // eval.confirm_hard_starts: and every state of the pool (its failures are in it already).
    if (last_eval_.pass && config_.eval.confirm_hard_starts && !hard_pool_.empty()) {
      const Eigen::Index n = static_cast<Eigen::Index>(hard_pool_.size()) / D_;
      const Eigen::MatrixXd pool = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          hard_pool_.data(), n, D_);
      EvalResult on_pool = evaluate_from(model_, live_, gate, pool);
      if (!on_pool.pass) {
        last_eval_ = std::move(on_pool);
        confirm_failed_ = config_.eval.confirm_sets + 1;
      }
    }
    eval_s_ += seconds_since(t_eval);
    loop_.success = last_eval_.pass;
    return true;
  }

  PpoLosses update() {
    const auto t_update = std::chrono::steady_clock::now();
    // The schedules follow the timesteps done, a counter of the resume state.
    const PpoLosses losses = ppo_.update(buffer_, rng_shuffle_, progress_remaining(loop_.timesteps, budget_));
    update_s_ += seconds_since(t_update);
    require_finite_training(losses.loss, policy_.params().data(),
                            policy_.params().size(), loop_.timesteps,
                            config_.ppo.learning_rate);
    loop_.last_loss = losses.loss;
    loop_.has_loss = true;
    if (curriculum_) curriculum_->on_rollout(score_.value());
    return losses;
  }

  // progress.csv's row (and the progress line); the rate counts the rollout's steps over the
  // whole iteration, evaluation and update included.
  void log_row(double mean_reward, const PpoLosses& losses, bool evaluated,
               std::chrono::steady_clock::time_point t_rollout) {
    const double rate = n_steps_ * K_ / std::max(1e-9, seconds_since(t_rollout));
    ProgressRow row;
    row.rollout = loop_.rollouts;
    row.timesteps = loop_.timesteps;
    row.mean_reward = mean_reward;
    row.losses = losses;
    row.policy_std = fixed::exp(policy_.log_std());
    row.cl_level = curriculum_ ? curriculum_->level(loop_.timesteps) : 0.0;
    row.cl_score = curriculum_ ? score_.value() : 0.0;
    row.evaluated = evaluated;
    row.eval_tests = last_eval_.tests;
    row.eval_passed = last_eval_.stopped_early ? std::string() : std::to_string(last_eval_.passed);
    row.eval_pass = last_eval_.pass;
    row.wall_s = wall();
    row.steps_per_s = rate;
    progress_rows_.push_back(row.csv());
    save_progress();
    if (options_.quiet) return;
    std::string eval_text;
    if (evaluated)
      eval_text = last_eval_.pass
                      ? fmt::format(" | eval PASS {}/{}{}", last_eval_.passed, last_eval_.tests,
                                    config_.eval.confirm_sets > 0
                                        ? fmt::format(" and {} confirmation sets", config_.eval.confirm_sets)
                                        : "")
                      : fmt::format(" | eval fail ({}{} of {} failed{})",
                                    confirm_failed_ > config_.eval.confirm_sets ? std::string("hard-start pool: ")
                                    : confirm_failed_ > 0 ? fmt::format("confirmation set {}: ", confirm_failed_)
                                                          : std::string(),
                                    last_eval_.failed, last_eval_.tests,
                                    last_eval_.stopped_early ? ", stopped early" : "");
    fmt::print("t {:>7} | reward {:.3f} | loss {:.4g} (pg {:.3g} vf {:.3g}) | std {:.3f}{} | {:.0f} steps/s{}\n",
               loop_.timesteps, mean_reward, losses.loss, losses.policy_loss, losses.value_loss, row.policy_std,
               curriculum_ ? fmt::format(" | cl {:.3f}", row.cl_level) : "", rate, eval_text);
    std::fflush(stdout);
  }

  void save_progress() const {
    std::string text = std::string(ProgressRow::header()) + "\n";
    for (const auto& r : progress_rows_) text += r + "\n";
    write_file_atomic(run_dir_ + "/progress.csv", text);
  }

  nlohmann::json meta() const {
    auto m = policy_meta(model_, "ppo", action_name_, protocol_.n_test);
    m["task"]["n_learn"] = config_.n_learn;
    if (obs_norm_) record_obs_normalization(m);
    record_network(m, policy_.shape());
    m["timesteps"] = loop_.timesteps;
    m["seed"] = config_.seed;
    record_test_error(m, config_.test_error());
    m["nlinkrl_version"] = NLINKRL_VERSION;
    return m;
  }

  // Everything the loop needs to go on exactly: counters, networks, optimiser, generators,
  // environments, curriculum. restore() is its inverse.
  ResumeState snapshot() {  // not const: the optimiser and batch expose their state mutably
    ResumeState s;
    static_cast<RunCounters&>(s) = loop_;
    const float* p = policy_.params().data();
    s.params.assign(p, p + policy_.params().size());
    const auto& m = ppo_.optimizer().exp_avg();
    s.adam_m.assign(m.data(), m.data() + m.size());
    const auto& v = ppo_.optimizer().exp_avg_sq();
    s.adam_v.assign(v.data(), v.data() + v.size());
    s.adam_steps = ppo_.optimizer().steps();
    s.rng_policy = rng_text(rng_policy_);
    s.rng_shuffle = rng_text(rng_shuffle_);
    s.rng_env = rng_text(envs_.rng());
    s.env_states.assign(envs_.states().data(), envs_.states().data() + envs_.states().size());
    s.episode_steps = envs_.episode_steps();
    s.episode_starts = episode_starts_;
    s.curriculum = curriculum_ ? curriculum_->to_json() : nlohmann::json();
    if (obs_norm_) s.normalizer["obs_rms"] = obs_norm_->to_json();
    if (reward_scaler_) s.normalizer["reward"] = reward_scaler_->to_json();
    if (config_.hard_starts > 0) s.hard_starts = {{"pool", hard_pool_}, {"next", hard_next_}, {"rng", rng_text(rng_hard_)}};
    return s;
  }

  // What this run's checkpoints must hold; a checkpoint that does not is skipped for an older
  // one (CheckpointManager::latest), never loaded out of bounds.
  void check_fits(const ResumeState& s) const {
    auto require = [](bool ok, const std::string& what) {
      if (!ok) throw UserError("resume state does not match the run's config.toml: " + what);
    };
    require(s.params.size() == policy_.params().size(),
            fmt::format("{} parameters, the network has {}", s.params.size(), policy_.params().size()));
    require(static_cast<int>(s.episode_steps.size()) == K_, fmt::format("{} copies, config has {}", s.episode_steps.size(), K_));
    require(static_cast<long>(s.env_states.size()) == static_cast<long>(K_) * D_,
            fmt::format("{} state values, {} copies x {} expected", s.env_states.size(), K_, D_));
    require(s.timesteps == static_cast<long>(s.rollouts) * n_steps_ * K_,
            fmt::format("{} timesteps after {} rollouts of {} x {}", s.timesteps, s.rollouts, n_steps_, K_));
    for (int n : s.episode_steps)
      require(n <= model_.task().max_episode_steps,
              fmt::format("an episode at step {}, beyond max_episode_steps {}", n, model_.task().max_episode_steps));
    if (curriculum_) make_curriculum(config_.curriculum, model_.links())->from_json(s.curriculum);
    // A normaliser that is not saved, or saved and not restored, must be impossible.
    const bool has_obs = s.normalizer.is_object() && s.normalizer.contains("obs_rms");
    const bool has_reward = s.normalizer.is_object() && s.normalizer.contains("reward");
    require(has_obs == config_.ppo.normalize_obs,
            fmt::format("ppo.normalize_obs is {} but the checkpoint has {} observation statistics",
                        config_.ppo.normalize_obs, has_obs ? "its" : "no"));
    require(has_reward == config_.ppo.normalize_reward,
            fmt::format("ppo.normalize_reward is {} but the checkpoint has {} return statistics",
                        config_.ppo.normalize_reward, has_reward ? "its" : "no"));
    if (has_obs) ObsNormalizer(D_).from_json(s.normalizer.at("obs_rms"));
    if (has_reward) RewardScaler(K_, config_.ppo.gamma).from_json(s.normalizer.at("reward"));
  }

  void restore() {
    const auto saved = checkpoints_.latest([this](const ResumeState& s) { check_fits(s); });
    if (!saved) throw UserError(fmt::format("'{}' has no checkpoint to resume from", run_dir_));
    const ResumeState& s = *saved;
    // The success checkpoint is written before policy.pt, the fresh test sets and summary.json:
    // a run killed in between resumes into that final phase; one with its summary is done.
    if (s.success && finished_run(run_dir_))
      throw UserError(fmt::format("the run in '{}' already succeeded", run_dir_));
    static_cast<RunCounters&>(loop_) = s;
    wall_before_ = s.wall_s;
    std::memcpy(policy_.params().data(), s.params.data(), s.params.size() * sizeof(float));
    ppo_.optimizer().exp_avg() = Eigen::Map<const Eigen::VectorXf>(s.adam_m.data(), s.adam_m.size());
    ppo_.optimizer().exp_avg_sq() = Eigen::Map<const Eigen::VectorXf>(s.adam_v.data(), s.adam_v.size());
    ppo_.optimizer().steps() = s.adam_steps;
    rng_restore(rng_policy_, s.rng_policy);
    rng_restore(rng_shuffle_, s.rng_shuffle);
    rng_restore(envs_.rng(), s.rng_env);
    envs_.states() = Eigen::Map<const Eigen::MatrixXd>(s.env_states.data(), K_, D_);
    for (int k = 0; k < K_; ++k) {
      envs_.set_episode_steps(k, s.episode_steps[k]);
      episode_starts_[k] = s.episode_starts[k];
    }
    if (curriculum_) curriculum_->from_json(s.curriculum);
    if (obs_norm_) obs_norm_->from_json(s.normalizer.at("obs_rms"));
    if (reward_scaler_) reward_scaler_->from_json(s.normalizer.at("reward"));
    if (config_.hard_starts > 0) {
      if (s.hard_starts.is_null()) throw UserError("resume state: no hard_starts, which run.hard_starts needs");
      try {
        s.hard_starts.at("pool").get_to(hard_pool_);
        s.hard_starts.at("next").get_to(hard_next_);
        rng_restore(rng_hard_, s.hard_starts.at("rng").get<std::string>());
      } catch (const nlohmann::json::exception& e) {
        throw UserError(fmt::format("resume state: hard_starts is damaged: {}", e.what()));
      }
      const std::size_t pool_max = static_cast<std::size_t>(kHardStartPool) * D_;
      if (hard_pool_.size() % D_ != 0 || hard_pool_.size() > pool_max || hard_next_ < 0 || hard_next_ >= kHardStartPool)
        throw UserError("resume state: hard_starts does not fit the run");
    }
    std::ifstream in(run_dir_ + "/progress.csv");
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line))
      if (!line.empty()) progress_rows_.push_back(line);
    if (static_cast<int>(progress_rows_.size()) < s.rollouts)
      throw UserError(fmt::format("'{}/progress.csv' has {} rows, its checkpoint {} rollouts: the run folder is damaged",
                                  run_dir_, progress_rows_.size(), s.rollouts));
    progress_rows_.resize(s.rollouts);
    last_eval_ = last_evaluation(progress_rows_);  // summary.json reports it
    loop_.last_eval_rollout = last_evaluated_rollout(progress_rows_);
  }

  // The final policy, re-tested on fresh initial states (one pass is not proof).
  TrainSummary finish() {
    checkpoints_.wait();  // the checkpoints are on disk before policy.pt
    save_policy(run_dir_ + "/policy.pt", exported_actor(), meta());
    TrainSummary out;
    for (int set = 0; set < config_.eval.reeval_sets; ++set) {
      const auto seed = reeval_seed(config_.seed, set);
      const EvalResult r = evaluate(model_, live_, protocol_, seed);
      out.reeval.push_back({seed, r.passed, r.tests, r.pass});
    }
    out.success = loop_.success;
    out.timesteps = loop_.timesteps;
    out.wall_s = wall();
    out.eval_passed = last_eval_.passed;  // 0 if the last evaluation stopped early
    out.eval_stopped_early = last_eval_.stopped_early;
    out.eval_tests = protocol_.n_test;
    out.test_error = config_.test_error();
    out.evaluations = loop_.evaluations;
    out.seed = config_.seed;
    out.links = model_.links();
    out.action = action_name_;
    out.copies = K_;
    out.curriculum = curriculum_ ? curriculum_->describe() : "none";
    out.rollout_s = rollout_s_;
    out.update_s = update_s_;
    out.eval_s = eval_s_;
    write_file_atomic(run_dir_ + "/summary.json", out.to_json().dump(2) + "\n");
    if (!options_.quiet) {
      fmt::print("nlinkrl train: {} after {} timesteps in {:.2f} s; re-evaluation passes:",
                 out.success ? "SUCCESS" : "no success", out.timesteps, out.wall_s);
      for (const auto& r : out.reeval) fmt::print(" {}/{}", r.passed, r.tests);
      fmt::print("\n  {}/policy.pt, summary.json, progress.csv, config.toml\n", run_dir_);
    }
    return out;
  }

  // Fixed for the run.
  const TrainConfig& config_;
  const std::string run_dir_;
  const TrainOptions options_;
  const PendulumModel model_;  // the unassisted system (evaluation); the batch adds the springs
  const int K_, D_, n_steps_;
  const double f_max_;
  const long budget_;
  const std::string action_name_;
  const std::chrono::steady_clock::time_point t_start_ = std::chrono::steady_clock::now();

  // The learning system.
  PendulumBatch envs_;
  ActorCritic policy_;
  Ppo ppo_;
  RolloutBuffer buffer_;
  std::unique_ptr<CurriculumPolicy> curriculum_;
  std::optional<ObsNormalizer> obs_norm_;    // ppo.normalize_obs: SB3 VecNormalize's obs_rms
  std::optional<RewardScaler> reward_scaler_;  // ppo.normalize_reward: its ret_rms and returns
  std::mt19937_64 rng_policy_, rng_shuffle_;
  // run.hard_starts: the initial states of tests that failed an evaluation or a confirmation
  // set (never a final fresh set), the last kHardStartPool of them, D values each.
  static constexpr int kHardStartPool = 64;
  std::mt19937_64 rng_hard_;
  std::vector<double> hard_pool_;
  int hard_next_ = 0;  // the slot the next failed start overwrites once the pool is full
  CheckpointManager checkpoints_;
  const EvalProtocol protocol_;
  ActorController live_;

  // The loop's state.
  LoopState loop_;
  double wall_before_ = 0;
  std::vector<std::uint8_t> episode_starts_, dones_;
  std::vector<std::string> progress_rows_;
  EvalResult last_eval_;
  int confirm_failed_ = 0;  // 1-based confirmation set that failed the last evaluation; 0 none
  SpringDampers springs_;
  bool springs_off_ = false;  // the curriculum has finished and handed over its zeros
  RolloutScore score_;        // the adaptive curriculum's input: early terminations count as 0
  double rollout_s_ = 0, update_s_ = 0, eval_s_ = 0;  // where this session's time went

  // Scratch, allocated once.
  Eigen::MatrixXf obs_, out_;
  Eigen::VectorXf values_, final_values_;
  std::vector<float> log_probs_;
  std::vector<double> forces_, scaled_rewards_;
  struct Truncated {
    int copy;
    Eigen::MatrixXf final_obs;  // D x 1
  };
  std::vector<Truncated> truncated_;
};

}  // namespace

int TrainSummary::reeval_passed() const {
  int n = 0;
  for (const auto& r : reeval) n += r.passed;
  return n;
}

int TrainSummary::reeval_tests() const {
  int n = 0;
  for (const auto& r : reeval) n += r.tests;
  return n;
}

nlohmann::json TrainSummary::to_json() const {
  nlohmann::json sets = nlohmann::json::array();
  for (const auto& r : reeval) sets.push_back({{"seed", r.seed}, {"passed", r.passed}, {"tests", r.tests}, {"pass", r.pass}});
  nlohmann::json j = {
      {"success", success},
      {"timesteps", timesteps},
      {"wall_s", wall_s},
      {"eval_passed", eval_passed},
      {"eval_stopped_early", eval_stopped_early},
      {"eval_tests", eval_tests},
      {"test_error", test_error_name(test_error)},
      {"evaluations", evaluations},
      {"seed", seed},
      {"links", links},
      {"action", action},
      {"copies", copies},
      {"curriculum", curriculum},
      {"reeval", sets},
      {"time_s", {{"rollouts", rollout_s}, {"updates", update_s}, {"evaluations", eval_s}}},
  };
  if (!attempts.empty()) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& a : attempts)
      list.push_back({{"seed", a.seed}, {"success", a.success}, {"timesteps", a.timesteps}, {"wall_s", a.wall_s},
                      {"evaluations", a.evaluations}});
    j["attempts"] = list;
  }
  return j;
}

TrainSummary TrainSummary::from_json(const nlohmann::json& j, const std::string& origin) {
  try {
    TrainSummary s;
    j.at("success").get_to(s.success);
    j.at("timesteps").get_to(s.timesteps);
    j.at("wall_s").get_to(s.wall_s);
    j.at("eval_passed").get_to(s.eval_passed);
    j.at("eval_stopped_early").get_to(s.eval_stopped_early);
    j.at("eval_tests").get_to(s.eval_tests);
    s.test_error = parse_test_error(j.at("test_error").get<std::string>(), "test_error");
    j.at("evaluations").get_to(s.evaluations);
    j.at("seed").get_to(s.seed);
    j.at("links").get_to(s.links);
    j.at("action").get_to(s.action);
    j.at("copies").get_to(s.copies);
    j.at("curriculum").get_to(s.curriculum);
    for (const auto& r : j.at("reeval"))
      s.reeval.push_back({r.at("seed").get<std::uint64_t>(), r.at("passed").get<int>(), r.at("tests").get<int>(),
                          r.at("pass").get<bool>()});
    const auto& t = j.at("time_s");
    t.at("rollouts").get_to(s.rollout_s);
    t.at("updates").get_to(s.update_s);
    t.at("evaluations").get_to(s.eval_s);
    if (j.contains("attempts"))
      for (const auto& a : j.at("attempts"))
        s.attempts.push_back({a.at("seed").get<std::uint64_t>(), a.at("success").get<bool>(),
                              a.at("timesteps").get<long>(), a.at("wall_s").get<double>(),
                              a.at("evaluations").get<int>()});
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("{} is damaged: {}", origin, e.what()));
  }
}

TrainSummary train(const TrainConfig& config, const std::string& run_dir, bool resume, const TrainOptions& options) {
  config.validate();
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec) throw UserError(fmt::format("cannot create run directory '{}': {}", run_dir, ec.message()));
  // One training per folder, as one sweep per folder: two resumes of one run would both write
  // its checkpoints and progress.csv.
  const DirectoryLock lock(run_dir, "training");
  // Temporaries of an earlier process of this run killed mid-write (progress.csv.tmp.PID):
  // under the lock nobody else writes here, and their process is gone.
  for (const std::string& d : {run_dir, run_dir + "/checkpoints"}) remove_stale_temporaries(d, ".tmp.", false);
  if (config.attempts > 1) return train_attempts(config, run_dir, resume, options);
  return TrainingRun(config, run_dir, options).run(resume);
}

}  // namespace nlinkrl
