#include "nlinkrl/rl/trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <fmt/format.h>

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
#include "nlinkrl/rl/ppo.hpp"
#include "nlinkrl/rl/rollout_buffer.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_math.hpp"
#include "nlinkrl/util/parse.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {
namespace fs = std::filesystem;

std::unique_ptr<CurriculumPolicy> make_curriculum(const CurriculumConfig& c, int links) {
  if (!c.enabled()) {
    if (c.adaptive) throw UserError("--cl-adaptive needs initial control values (--cl-values)");
    return nullptr;
  }
  if (c.adaptive) {
    if (!c.schedule.empty()) throw UserError("--cl-adaptive takes --cl-values, not a schedule");
    return std::make_unique<AdaptiveCurriculum>(parse_double_list(c.values, "--cl-values"),
                                                c.adaptive_params, c.damping, links);
  }
  const DecayFunction f = parse_decay_function(c.function);
  Schedule s = c.schedule.empty() ? Schedule::from_values(c.values, c.decay_steps, links)
                                  : Schedule::parse(c.schedule, links);
  return std::make_unique<Curriculum>(std::move(s), f, c.factor, c.damping);
}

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

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Evaluation i of a run gets its own initial states; re-evaluation sets are disjoint from them.
std::uint64_t eval_seed(std::uint64_t seed, int i) { return seed * 1000003ULL + 17ULL * i + 1; }
std::uint64_t reeval_seed(std::uint64_t seed, int set) { return seed * 1000003ULL + 999983ULL * (set + 1) + 7; }

const char* kProgressHeader =
    "rollout,timesteps,mean_reward,loss,policy_loss,value_loss,entropy,approx_kl,clip_fraction,"
    "std,cl_level,cl_score,eval_tests,eval_passed,eval_pass,wall_s,steps_per_s";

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

nlohmann::json train(const TrainConfig& config, const std::string& run_dir, bool resume,
                     const TrainOptions& options) {
  config.validate();
  const auto t_start = std::chrono::steady_clock::now();
  std::error_code ec;
  fs::create_directories(run_dir, ec);
  if (ec) throw UserError(fmt::format("cannot create run directory '{}': {}", run_dir, ec.message()));

  // --- Set-up: the unassisted model (evaluation), the training batch, networks, optimiser.
  const PendulumModel model(config.model, config.task);
  const int K = config.copies, D = model.state_dim();
  const int n_steps = config.rollout_steps();
  const double f_max = model.task().force_max;
  const auto& ppo_cfg = config.ppo;
  PendulumBatch envs(model, K, config.seed);
  ActorCritic policy(D, ppo_cfg.hidden, config.discrete(), ppo_cfg.log_std_init, config.seed);
  Ppo ppo(policy, ppo_cfg);
  RolloutBuffer buffer(n_steps, K, D, 1);
  auto curriculum = make_curriculum(config.curriculum, model.links());
  std::mt19937_64 rng_policy = random_stream(config.seed, 1), rng_shuffle = random_stream(config.seed, 2);
  CheckpointManager checkpoints(run_dir, config.keep_checkpoints);
  const std::string action_name = config.discrete() ? "discrete" : "continuous";

  ResumeState st;
  std::vector<std::uint8_t> episode_starts(K, 1);
  std::vector<std::string> progress_rows;
  if (resume) {
    // What this run's checkpoints must hold; a checkpoint that does not is skipped for an
    // older one (CheckpointManager::latest), never loaded out of bounds.
    const auto fits = [&](const ResumeState& s) {
      auto require = [](bool ok, const std::string& what) {
        if (!ok) throw UserError("resume state does not match the run's config.toml: " + what);
      };
      require(static_cast<std::int64_t>(s.params.size()) == policy.params().numel(),
              fmt::format("{} parameters, the network has {}", s.params.size(), policy.params().numel()));
      require(static_cast<int>(s.episode_steps.size()) == K, fmt::format("{} copies, config has {}", s.episode_steps.size(), K));
      require(static_cast<long>(s.env_states.size()) == static_cast<long>(K) * D,
              fmt::format("{} state values, {} copies x {} expected", s.env_states.size(), K, D));
      require(s.timesteps == static_cast<long>(s.rollouts) * n_steps * K,
              fmt::format("{} timesteps after {} rollouts of {} x {}", s.timesteps, s.rollouts, n_steps, K));
      for (int n : s.episode_steps)
        require(n <= model.task().max_episode_steps,
                fmt::format("an episode at step {}, beyond max_episode_steps {}", n, model.task().max_episode_steps));
      if (curriculum) make_curriculum(config.curriculum, model.links())->from_json(s.curriculum);
    };
    auto saved = checkpoints.latest(fits);
    if (!saved) throw UserError(fmt::format("'{}' has no checkpoint to resume from", run_dir));
    st = *saved;
    if (st.success) throw UserError(fmt::format("the run in '{}' already succeeded", run_dir));
    torch::NoGradGuard no_grad;
    std::memcpy(policy.params().data_ptr<float>(), st.params.data(), st.params.size() * sizeof(float));
    ppo.optimizer().exp_avg() = Eigen::Map<const Eigen::VectorXf>(st.adam_m.data(), st.adam_m.size());
    ppo.optimizer().exp_avg_sq() = Eigen::Map<const Eigen::VectorXf>(st.adam_v.data(), st.adam_v.size());
    ppo.optimizer().steps() = st.adam_steps;
    rng_restore(rng_policy, st.rng_policy);
    rng_restore(rng_shuffle, st.rng_shuffle);
    rng_restore(envs.rng(), st.rng_env);
    envs.states() = Eigen::Map<const Eigen::MatrixXd>(st.env_states.data(), K, D);
    for (int k = 0; k < K; ++k) {
      envs.set_episode_steps(k, st.episode_steps[k]);
      episode_starts[k] = st.episode_starts[k];
    }
    if (curriculum) curriculum->from_json(st.curriculum);
    std::ifstream in(run_dir + "/progress.csv");
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line))
      if (!line.empty()) progress_rows.push_back(line);
    if (static_cast<int>(progress_rows.size()) < st.rollouts)
      throw UserError(fmt::format("'{}/progress.csv' has {} rows, its checkpoint {} rollouts: the run folder is damaged",
                                  run_dir, progress_rows.size(), st.rollouts));
    progress_rows.resize(st.rollouts);
  } else {
    envs.reset_all();
  }
  write_file_atomic(run_dir + "/config.toml", config.to_toml());

  auto save_progress = [&] {
    std::string text = std::string(kProgressHeader) + "\n";
    for (const auto& r : progress_rows) text += r + "\n";
    write_file_atomic(run_dir + "/progress.csv", text);
  };
  auto meta = [&] {
    auto m = policy_meta(model, "ppo", action_name);
    m["timesteps"] = st.timesteps;
    m["seed"] = config.seed;
    record_test_error(m, config.test_error());
    m["nlinkrl_version"] = "0.1.0";  // CMakeLists project(VERSION): keep the two together
    return m;
  };
  auto capture = [&] {
    const float* p = policy.params().data_ptr<float>();
    st.params.assign(p, p + policy.params().numel());
    const auto& m = ppo.optimizer().exp_avg();
    st.adam_m.assign(m.data(), m.data() + m.size());
    const auto& v = ppo.optimizer().exp_avg_sq();
    st.adam_v.assign(v.data(), v.data() + v.size());
    st.adam_steps = ppo.optimizer().steps();
    st.rng_policy = rng_text(rng_policy);
    st.rng_shuffle = rng_text(rng_shuffle);
    st.rng_env = rng_text(envs.rng());
    st.env_states.assign(envs.states().data(), envs.states().data() + envs.states().size());
    st.episode_steps = envs.episode_steps();
    st.episode_starts = episode_starts;
    st.curriculum = curriculum ? curriculum->to_json() : nlohmann::json();
  };

  EvalProtocol protocol = EvalProtocol::from_task(model.task());
  protocol.n_eval = config.eval.n_eval;
  protocol.required = config.eval.required;
  protocol.blowup = config.eval.blowup;
  protocol.test_error = config.test_error();
  ActorController live(policy, f_max);
  EvalResult last_eval;
  bool evaluated = false;

  Eigen::MatrixXf obs(D, K), out;
  Eigen::VectorXf values(K), final_values;
  std::vector<float> log_probs(K);
  std::vector<double> forces(K);
  SpringDampers springs;
  bool springs_off = false;  // the curriculum has finished and handed over its zeros
  RolloutScore score;  // the adaptive curriculum's input: early terminations count as 0
  const double wall_before = st.wall_s;
  double rollout_s = 0, update_s = 0, eval_s = 0;  // where this session's time went
  const long budget = config.budget();

  if (!options.quiet)
    fmt::print("nlinkrl train: {} links, {} actions, seed {}, budget {} timesteps, {} cop{}{}\n", model.links(),
               action_name, config.seed, budget, K, K == 1 ? "y" : "ies",
               curriculum ? ", curriculum " + curriculum->describe() : "");

  // --- The loop: collect a rollout, maybe evaluate, update.
  while (st.timesteps < budget && !st.success) {
    const auto t_rollout = std::chrono::steady_clock::now();
    buffer.clear();
    score.clear();
    for (int t = 0; t < n_steps; ++t) {
      // Once finished the coefficients stay exactly zero: hand them over once, then the
      // batch runs the unassisted system with no per-step curriculum cost at all.
      if (curriculum && !springs_off) {
        curriculum->apply(st.timesteps, envs, springs);
        springs_off = curriculum->finished(st.timesteps);
      }
      // Observation = state; one actor and one critic call for the whole batch.
      obs = envs.states().transpose().cast<float>();
      float* obs_row = buffer.obs_row();
      for (int k = 0; k < K; ++k)
        for (int i = 0; i < D; ++i) obs_row[k * D + i] = obs(i, k);
      policy.actor_forward(obs, out);
      policy.critic_forward(obs, values);
      float* act = buffer.action_row();
      const GaussianHead gauss(policy.log_std());
      for (int k = 0; k < K; ++k) {
        if (policy.discrete()) {
          const TwoWayHead head(out(0, k), out(1, k));
          const int a = head.sample(uniform01(rng_policy));
          act[k] = static_cast<float>(a);
          log_probs[k] = head.log_prob(a);
          forces[k] = a == 1 ? f_max : -f_max;
        } else {
          const float a = gauss.sample(out(0, k), standard_normal(rng_policy));
          act[k] = a;  // the buffer keeps the unclipped sample; only the env sees the clip
          log_probs[k] = gauss.log_prob(gauss.z(a, out(0, k)));
          forces[k] = std::clamp(static_cast<double>(a), -1.0, 1.0) * f_max;
        }
      }
      envs.step(forces.data());
      if (curriculum) score.add(envs);
      buffer.add(envs.rewards().data(), episode_starts.data(), values.data(), log_probs.data());
      // Time-limit truncation is not a terminal state: bootstrap with V(final state).
      for (int k = 0; k < K; ++k) {
        if (!envs.truncated()[k]) continue;
        Eigen::MatrixXf final_obs = envs.states().row(k).transpose().cast<float>();
        policy.critic_forward(final_obs, final_values);
        buffer.bootstrap_truncation(t, k, ppo_cfg.gamma, final_values[0]);
      }
      for (int k = 0; k < K; ++k) episode_starts[k] = envs.terminated()[k] || envs.truncated()[k];
      envs.reset_done();
      st.timesteps += K;
    }
    obs = envs.states().transpose().cast<float>();
    policy.critic_forward(obs, values);
    rollout_s += seconds_since(t_rollout);
    buffer.compute_returns_and_advantages(values.data(), episode_starts.data(), ppo_cfg.gamma,
                                          ppo_cfg.gae_lambda);
    const double mean_reward = buffer.mean_reward();
    ++st.rollouts;

    // The paper's gate: evaluate when the rollout's mean reward and the last loss are good.
    evaluated = false;
    if (mean_reward > config.eval.reward_threshold && st.has_loss &&
        st.last_loss < config.eval.loss_threshold) {
      EvalProtocol gate = protocol;
      gate.stop_early = true;  // the run only needs to know whether it passes
      const auto t_eval = std::chrono::steady_clock::now();
      last_eval = evaluate(model, live, gate, eval_seed(config.seed, st.evaluations++));
      eval_s += seconds_since(t_eval);
      evaluated = true;
      st.success = last_eval.pass;
    }
    PpoLosses losses;
    if (!st.success) {
      const auto t_update = std::chrono::steady_clock::now();
      losses = ppo.update(buffer, rng_shuffle);
      update_s += seconds_since(t_update);
      require_finite_training(losses.loss, policy.params().data_ptr<float>(),
                              static_cast<std::size_t>(policy.params().numel()), st.timesteps, ppo_cfg.learning_rate);
      st.last_loss = losses.loss;
      st.has_loss = true;
      if (curriculum) curriculum->on_rollout(score.value());
    }

    const double wall = wall_before + seconds_since(t_start);
    const double rate = n_steps * K / std::max(1e-9, seconds_since(t_rollout));
    const double level = curriculum ? curriculum->level(st.timesteps) : 0.0;
    progress_rows.push_back(fmt::format(
        "{},{},{:.6f},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6f},{},{},{},{:.3f},{:.0f}",
        st.rollouts, st.timesteps, mean_reward, losses.loss, losses.policy_loss, losses.value_loss,
        losses.entropy, losses.approx_kl, losses.clip_fraction, fixed::exp(policy.log_std()), level,
        curriculum ? score.value() : 0.0,
        // An evaluation stopped at its first failed test leaves eval_passed empty: it is not
        // known how many would have passed (eval_pass says 0).
        evaluated ? last_eval.tests : 0,
        evaluated ? (last_eval.stopped_early ? std::string() : std::to_string(last_eval.passed)) : "0",
        evaluated ? (last_eval.pass ? "1" : "0") : "", wall, rate));
    save_progress();
    if (!options.quiet) {
      std::string eval_text;
      if (evaluated)
        eval_text = last_eval.pass ? fmt::format(" | eval PASS {}/{}", last_eval.passed, last_eval.tests)
                                   : fmt::format(" | eval fail ({} of {} failed{})", last_eval.failed,
                                                 last_eval.tests, last_eval.stopped_early ? ", stopped early" : "");
      fmt::print("t {:>7} | reward {:.3f} | loss {:.4g} (pg {:.3g} vf {:.3g}) | std {:.3f}{} | {:.0f} steps/s{}\n",
                 st.timesteps, mean_reward, losses.loss, losses.policy_loss, losses.value_loss,
                 fixed::exp(policy.log_std()), curriculum ? fmt::format(" | cl {:.3f}", level) : "", rate,
                 eval_text);
      std::fflush(stdout);
    }
    if (st.rollouts % config.checkpoint_every == 0 || st.success || st.timesteps >= budget) {
      st.wall_s = wall;
      capture();
      checkpoints.save(st, actor_module(policy, f_max), meta());
    }
  }

  // --- The final policy, re-tested on fresh initial states (one pass is not proof).
  save_policy(run_dir + "/policy.pt", actor_module(policy, f_max), meta());
  nlohmann::json reeval = nlohmann::json::array();
  for (int set = 0; set < config.eval.reeval_sets; ++set) {
    const auto seed = reeval_seed(config.seed, set);
    const EvalResult r = evaluate(model, live, protocol, seed);
    reeval.push_back({{"seed", seed}, {"passed", r.passed}, {"tests", r.tests}, {"pass", r.pass}});
  }
  const double wall_total = wall_before + seconds_since(t_start);
  nlohmann::json summary = {
      {"success", st.success},
      {"timesteps", st.timesteps},
      {"wall_s", wall_total},
      {"eval_passed", last_eval.passed},  // 0 if the last evaluation stopped early
      {"eval_stopped_early", last_eval.stopped_early},
      {"eval_tests", model.task().n_test},
      {"test_error", test_error_name(config.test_error())},
      {"evaluations", st.evaluations},
      {"seed", config.seed},
      {"links", model.links()},
      {"action", action_name},
      {"copies", K},
      {"curriculum", curriculum ? curriculum->describe() : "none"},
      {"reeval", reeval},
      {"time_s", {{"rollouts", rollout_s}, {"updates", update_s}, {"evaluations", eval_s}}},
  };
  write_file_atomic(run_dir + "/summary.json", summary.dump(2) + "\n");
  if (!options.quiet) {
    fmt::print("nlinkrl train: {} after {} timesteps in {:.2f} s; re-evaluation passes:", st.success ? "SUCCESS" : "no success",
               st.timesteps, wall_total);
    for (const auto& r : reeval) fmt::print(" {}/{}", r["passed"].get<int>(), r["tests"].get<int>());
    fmt::print("\n  {}/policy.pt, summary.json, progress.csv, config.toml\n", run_dir);
  }
  return summary;
}

}  // namespace nlinkrl
