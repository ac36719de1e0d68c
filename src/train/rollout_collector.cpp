#include "nlinkrl/train/rollout_collector.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/rl/action_head.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/json_integer.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {

RolloutCollector::RolloutCollector(const TrainConfig& config, Normalizers& normalizers, HardStartPool* hard_starts)
    : K_(config.copies),
      D_(PendulumModel(config.model, config.task).state_dim()),
      n_steps_(config.rollout_steps()),
      f_max_(PendulumModel(config.model, config.task).task().force_max),
      gamma_(config.ppo.gamma),
      gae_lambda_(config.ppo.gae_lambda),
      normalizers_(normalizers),
      hard_starts_(hard_starts),
      envs_(PendulumModel(config.model, config.training_task()), K_, config.seed),
      buffer_(n_steps_, K_, D_, 1),
      rng_policy_(random_stream(config.seed, 1)),
      episode_starts_(K_, 1),
      dones_(K_),
      obs_(D_, K_),
      values_(K_),
      log_probs_(K_),
      forces_(K_),
      scaled_rewards_(K_) {}

void RolloutCollector::reset() {
  envs_.reset_all();
  count_observations();
}

// The observations the envs now show, counted by the normaliser (SB3: every observation a
// step or reset returns, before it is normalised).
void RolloutCollector::count_observations() {
  if (!normalizers_.obs()) return;
  obs_ = envs_.states().transpose().cast<float>();
  normalizers_.count(obs_);
}

// The network's input: the states as float, normalised with the statistics as they are.
void RolloutCollector::observe() {
  obs_ = envs_.states().transpose().cast<float>();
  normalizers_.normalize(obs_);
}

double RolloutCollector::collect(const ActorCritic& policy, CurriculumStage* curriculum, long& timesteps) {
  buffer_.clear();
  if (curriculum) curriculum->start_rollout();
  for (int t = 0; t < n_steps_; ++t) {
    if (curriculum) curriculum->before_step(timesteps, envs_);
    // Observation = state (normalised if configured); one actor and one critic call for the batch.
    observe();
    float* obs_row = buffer_.obs_row();
    for (int k = 0; k < K_; ++k)
      for (int i = 0; i < D_; ++i) obs_row[k * D_ + i] = obs_(i, k);
    policy.actor_forward(obs_, out_);
    policy.critic_forward(obs_, values_);
    sample_actions(policy, buffer_.action_row());
    envs_.step(forces_.data());
    if (curriculum) curriculum->after_step(envs_);
    for (int k = 0; k < K_; ++k) dones_[k] = envs_.terminated()[k] || envs_.truncated()[k];
    // PPO learns from the scaled rewards; the buffer's mean reward stays the environment's.
    const double* rewards = normalizers_.learning_rewards(envs_.rewards().data(), dones_.data(), scaled_rewards_);
    buffer_.add(rewards, episode_starts_.data(), values_.data(), log_probs_.data(), envs_.rewards().data());
    // Time-limit truncation is not a terminal state: bootstrap with V(final state). The
    // final states are kept before the reset; SB3 normalises them after counting the
    // observations that follow (the reset copies' first states).
    truncated_.clear();
    for (int k = 0; k < K_; ++k)
      if (envs_.truncated()[k]) truncated_.push_back({k, envs_.states().row(k).transpose().cast<float>()});
    for (int k = 0; k < K_; ++k) episode_starts_[k] = dones_[k];
    envs_.reset_done();
    if (hard_starts_) hard_starts_->replay(dones_, envs_.states());
    count_observations();
    bootstrap_truncations(policy, t);
    timesteps += K_;
  }
  observe();
  policy.critic_forward(obs_, values_);
  buffer_.compute_returns_and_advantages(values_.data(), episode_starts_.data(), gamma_, gae_lambda_);
  return buffer_.mean_reward();
}

void RolloutCollector::bootstrap_truncations(const ActorCritic& policy, int t) {
  for (auto& [k, final_obs] : truncated_) {
    normalizers_.normalize(final_obs);
    policy.critic_forward(final_obs, final_values_);
    buffer_.bootstrap_truncation(t, k, gamma_, final_values_[0]);
  }
}

// One action per copy from the head on the actor's output: the buffer keeps the action and
// its log-probability, the env gets the force.
void RolloutCollector::sample_actions(const ActorCritic& policy, float* act) {
  const GaussianHead gauss(policy.log_std());
  for (int k = 0; k < K_; ++k) {
    if (policy.discrete()) {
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

nlohmann::json RolloutCollector::to_json() const {
  const Eigen::MatrixXd& s = envs_.states();
  return {{"rng_policy", rng_state_text(rng_policy_)},
          {"rng_env", rng_state_text(envs_.rng())},
          {"env_states", std::vector<double>(s.data(), s.data() + s.size())},
          {"episode_steps", envs_.episode_steps()},
          {"episode_starts", episode_starts_}};
}

void RolloutCollector::from_json(const nlohmann::json& j) {
  std::string rng_policy, rng_env;
  std::vector<double> states;
  std::vector<int> steps;
  std::vector<std::uint8_t> starts;
  try {
    j.at("rng_policy").get_to(rng_policy);
    j.at("rng_env").get_to(rng_env);
    j.at("env_states").get_to(states);
    steps = json_integers_as<int>(j.at("episode_steps"), "resume state episode_steps");
    starts = json_integers_as<std::uint8_t>(j.at("episode_starts"), "resume state episode_starts");
  } catch (const nlohmann::json::exception& e) {
    throw UserError(fmt::format("resume state has a missing or mistyped collector field: {}", e.what()));
  }
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw UserError("resume state: " + what);
  };
  const int max_steps = envs_.model().task().max_episode_steps;
  require(!steps.empty(), "episode_steps is empty");
  require(starts.size() == steps.size(), "episode_starts and episode_steps differ in size");
  require(static_cast<int>(steps.size()) == K_,
          fmt::format("does not match the run's config.toml: {} copies, config has {}", steps.size(), K_));
  require(std::all_of(starts.begin(), starts.end(), [](std::uint8_t b) { return b <= 1; }),
          "episode_starts holds a value other than 0 or 1");
  require(std::all_of(steps.begin(), steps.end(), [](int n) { return n >= 0; }), "episode_steps holds a negative step count");
  for (int n : steps)
    require(n <= max_steps, fmt::format("does not match the run's config.toml: an episode at step {}, beyond "
                                        "max_episode_steps {}", n, max_steps));
  require(static_cast<long>(states.size()) == static_cast<long>(K_) * D_,
          fmt::format("does not match the run's config.toml: {} state values, {} copies x {} expected", states.size(),
                      K_, D_));
  require(std::all_of(states.begin(), states.end(), [](double x) { return std::isfinite(x); }), "env_states are not finite");
  restore_rng_state(rng_policy_, rng_policy);
  restore_rng_state(envs_.rng(), rng_env);
  envs_.states() = Eigen::Map<const Eigen::MatrixXd>(states.data(), K_, D_);
  for (int k = 0; k < K_; ++k) envs_.set_episode_steps(k, steps[k]);
  episode_starts_ = starts;
}

}  // namespace nlinkrl
