// Training throughput: rollout steps per second, one PPO minibatch update (analytic
// gradients and LibTorch autograd), one whole evaluation, and the curriculum's cost per step.
#include <random>

#include <fmt/format.h>

#include "bench.hpp"
#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/curriculum/schedule.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/rl/actor_controller.hpp"
#include "nlinkrl/rl/obs_normalizer.hpp"
#include "nlinkrl/rl/ppo.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl::cli {
namespace {

PendulumModel model_of(int links) {
  ModelOptions o;
  o.links = links;
  return PendulumModel(o);
}

// The paper's Table 5 scheme of each system (exponential decay, f = 0.005), as training runs it.
Curriculum paper_curriculum(int links) {
  switch (links) {
    case 1: return Curriculum(Schedule::from_values("1,0.8", 7000));
    case 2: return Curriculum(Schedule::from_values("1,20,5", 15000));
    case 3: return Curriculum(Schedule::from_values("1,16,8,4", 30000));
  }
  throw UserError(fmt::format("no paper curriculum for {} links", links));
}

// One rollout step as the trainer does it: observe, actor + critic, sample, step, reset;
// with_curriculum: the paper's coefficients for this system updated before the step;
// normalized: the observation counted and normalised as ppo.normalize_obs does.
void bench_rollout(benchmark::State& st, int links, bool with_curriculum = false, bool normalized = false) {
  const PendulumModel model = model_of(links);
  PendulumBatch envs(model, 1, 1);
  envs.reset_all();
  ActorCritic policy(model.state_dim(), 64, false, 0.0, 1);
  std::mt19937_64 rng(3);
  Eigen::MatrixXf obs, out;
  Eigen::VectorXf value;
  const Curriculum cl = paper_curriculum(links);
  const long end = cl.schedule().end_step();
  SpringDampers sd;
  ObsNormalizer normalizer(model.state_dim());
  long t = 0;
  for (auto _ : st) {
    if (with_curriculum) {
      cl.apply(t, envs, sd);
      if (++t == end) t = 0;  // stay inside the decay: the costly phase
    }
    obs = envs.states().transpose().cast<float>();
    if (normalized) {
      normalizer.update(obs);
      normalizer.normalize(obs);
    }
    policy.actor_forward(obs, out);
    policy.critic_forward(obs, value);
    const double f = std::clamp(static_cast<double>(out(0, 0) + static_cast<float>(standard_normal(rng))), -1.0, 1.0) * model.task().force_max;
    envs.step(&f);
    envs.reset_done();
    benchmark::DoNotOptimize(value.data());
  }
  st.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}

// The normaliser's own work in a rollout step of one copy, alone: count the observation, then
// normalise it (ppo.normalize_obs). The observations are 256 states a rollout could see,
// cycled, so the statistics keep moving as in training. ns_per_step / (1 / steps_per_s of
// ppo/rollout) is its share of a step, measured without the rest of the step's noise.
void bench_normalizer(benchmark::State& st, int links) {
  const PendulumModel model = model_of(links);
  PendulumBatch envs(model, 256, 5);
  envs.reset_all();
  const Eigen::MatrixXf states = envs.states().transpose().cast<float>();
  ObsNormalizer normalizer(model.state_dim());
  Eigen::MatrixXf obs(model.state_dim(), 1);
  Eigen::Index k = 0;
  for (auto _ : st) {
    obs = states.col(k);
    if (++k == states.cols()) k = 0;
    normalizer.update(obs);
    normalizer.normalize(obs);
    benchmark::DoNotOptimize(obs.data());
  }
  st.counters["ns_per_step"] = benchmark::Counter(static_cast<double>(st.iterations()) * 1e-9,
                                                  benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void bench_update(benchmark::State& st, int links, bool autograd, const NetworkShape& shape = {}) {
  const PendulumModel model = model_of(links);
  ActorCritic policy(model.state_dim(), shape, false, 0.0, 1);
  PpoConfig c;
  const int B = c.batch_size;
  std::mt19937_64 rng(2);
  Eigen::MatrixXf obs(model.state_dim(), B);
  std::vector<float> act(B), old(B), adv(B), ret(B);
  for (int i = 0; i < obs.size(); ++i) obs.data()[i] = 0.05f * static_cast<float>(standard_normal(rng));
  for (int i = 0; i < B; ++i) {
    act[i] = static_cast<float>(standard_normal(rng));
    old[i] = -1.0f + 0.1f * static_cast<float>(standard_normal(rng));
    adv[i] = static_cast<float>(standard_normal(rng));
    ret[i] = static_cast<float>(standard_normal(rng));
  }
  FlatAdam adam(static_cast<std::int64_t>(policy.params().size()), 1e-6, c.adam_eps);  // tiny steps: the batch stays valid
  Eigen::VectorXf grad;
  for (auto _ : st) {
    if (autograd)
      ppo_gradient_autograd(policy, obs, act.data(), old.data(), adv.data(), ret.data(), c, grad);
    else
      ppo_gradient(policy, obs, act.data(), old.data(), adv.data(), ret.data(), c, grad);
    const double coef = c.max_grad_norm / (grad.norm() + 1e-6);
    if (coef < 1.0) grad *= static_cast<float>(coef);
    adam.step(policy.params().data(), grad.data());
  }
  st.counters["us_per_update"] = benchmark::Counter(static_cast<double>(st.iterations()) * 1e-6,
                                                    benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// One whole evaluation of the paper's protocol with the live actor (no early stop).
void bench_evaluation(benchmark::State& st, int links) {
  const PendulumModel model = model_of(links);
  ActorCritic policy(model.state_dim(), 64, false, 0.0, 1);
  ActorController controller(policy, model.task().force_max);
  const EvalProtocol p = EvalProtocol::of(model);
  for (auto _ : st) benchmark::DoNotOptimize(evaluate(model, controller, p, 7).passed);
  st.counters["s_per_evaluation"] = benchmark::Counter(static_cast<double>(st.iterations()),
                                                       benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  st.counters["test_steps_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()) * p.n_test * p.n_eval,
                                                       benchmark::Counter::kIsRate);
}

// Environment step: without springs; with the t = 0 springs held (what the spring terms of the
// dynamics cost); with the coefficients updated before each step, as training does.
// fixed_states: every step starts from the next of the same 256 reset states in every mode,
// so the modes differ only in the curriculum's work. Otherwise the copy runs freely under a
// constant force, and the springs also change the trajectory (how often it falls and resets).
enum class SpringMode { none, held, updated };

const char* to_string(SpringMode m) {
  return m == SpringMode::none ? "without" : m == SpringMode::held ? "held" : "with";
}

void bench_curriculum(benchmark::State& st, int links, SpringMode mode, bool fixed_states) {
  const PendulumModel model = model_of(links);
  PendulumBatch envs(model, 1, 1);
  constexpr int kStarts = 256;
  Eigen::MatrixXd starts(kStarts, model.state_dim());
  for (int i = 0; i < kStarts; ++i) {
    envs.reset_all();
    starts.row(i) = envs.states().row(0);
  }
  int next_start = 0;
  const Curriculum cl = paper_curriculum(links);
  const long end = cl.schedule().end_step();
  SpringDampers sd;
  long t = 0;
  if (mode == SpringMode::held) {
    cl.coefficients(0, sd);
    envs.set_spring_dampers(sd);
  }
  for (auto _ : st) {
    if (mode == SpringMode::updated) {
      cl.apply(t, envs, sd);
      if (++t == end) t = 0;
    }
    if (fixed_states) {
      envs.states().row(0) = starts.row(next_start);
      next_start = (next_start + 1) % kStarts;
    }
    const double f = 0.5;
    envs.step(&f);
    envs.reset_done();
  }
  st.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}

// The per-step update alone (no step): its share of a step, apart from what the springs change
// in the trajectory (how often copies terminate and reset).
void bench_curriculum_update(benchmark::State& st, int links) {
  const PendulumModel model = model_of(links);
  PendulumBatch envs(model, 1, 1);
  const Curriculum cl = paper_curriculum(links);
  const long end = cl.schedule().end_step();
  SpringDampers sd;
  long t = 0;
  for (auto _ : st) {
    cl.apply(t, envs, sd);
    benchmark::ClobberMemory();  // the coefficients written into the batch count as used
    if (++t == end) t = 0;
  }
  st.counters["ns_per_update"] = benchmark::Counter(static_cast<double>(st.iterations()) * 1e-9,
                                                    benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

}  // namespace

void register_ppo_benchmarks() {
  for (int links : {1, 2, 3}) {
    register_bench(fmt::format("ppo/rollout/links:{}", links), {{"bench", "rollout"}, {"links", links}, {"copies", 1}},
                   [links](benchmark::State& st) { bench_rollout(st, links); });
    register_bench(fmt::format("ppo/rollout/links:{}/normalized", links),
                   {{"bench", "rollout"}, {"links", links}, {"copies", 1}, {"normalize_obs", true}},
                   [links](benchmark::State& st) { bench_rollout(st, links, false, true); });
  }
  for (int links : {1, 2, 3})
    register_bench(fmt::format("ppo/normalizer/links:{}", links), {{"bench", "normalizer"}, {"links", links}},
                   [links](benchmark::State& st) { bench_normalizer(st, links); });
  for (bool autograd : {false, true})
    register_bench(fmt::format("ppo/minibatch_update/{}", autograd ? "torch" : "eigen"),
                   {{"bench", "minibatch_update"}, {"backend", autograd ? "torch" : "eigen"}, {"links", 1}, {"batch", 64}},
                   [autograd](benchmark::State& st) { bench_update(st, 1, autograd); });
  // A non-default network (ppo.actor_layers = 3, actor_hidden = 128, activation = "relu").
  const NetworkShape deep{3, 128, 2, 64, Activation::kRelu};
  for (bool autograd : {false, true})
    register_bench(fmt::format("ppo/minibatch_update/{}/actor:3x128/relu", autograd ? "torch" : "eigen"),
                   {{"bench", "minibatch_update"}, {"backend", autograd ? "torch" : "eigen"}, {"links", 1}, {"batch", 64},
                    {"actor", "3x128"}, {"critic", "2x64"}, {"activation", "relu"}},
                   [autograd, deep](benchmark::State& st) { bench_update(st, 1, autograd, deep); });
  for (int links : {1, 2, 3})
    register_bench(fmt::format("ppo/evaluation/links:{}", links), {{"bench", "evaluation"}, {"links", links}},
                   [links](benchmark::State& st) { bench_evaluation(st, links); });
  for (bool fixed_states : {true, false})
    for (int links : {1, 3})
      for (SpringMode mode : {SpringMode::none, SpringMode::held, SpringMode::updated})
        register_bench(fmt::format("curriculum/{}/links:{}/{}", fixed_states ? "env_step" : "env_run",
                                   links, to_string(mode)),
                       {{"bench", "curriculum"}, {"step", fixed_states ? "env" : "env_run"}, {"links", links},
                        {"curriculum", mode == SpringMode::updated}, {"springs", mode != SpringMode::none}},
                       [links, mode, fixed_states](benchmark::State& st) {
                         bench_curriculum(st, links, mode, fixed_states);
                       });
  for (int links : {1, 3})
    register_bench(fmt::format("curriculum/update/links:{}", links),
                   {{"bench", "curriculum"}, {"step", "update"}, {"links", links}, {"curriculum", true}},
                   [links](benchmark::State& st) { bench_curriculum_update(st, links); });
  // The same cost against a whole rollout step (actor, critic, sampling, env), as in training.
  for (int links : {1, 3})
    for (bool cl : {false, true})
      register_bench(fmt::format("curriculum/rollout_step/links:{}/{}", links, cl ? "with" : "without"),
                     {{"bench", "curriculum"}, {"step", "rollout"}, {"links", links}, {"curriculum", cl}},
                     [links, cl](benchmark::State& st) { bench_rollout(st, links, cl); });
}

}  // namespace nlinkrl::cli
