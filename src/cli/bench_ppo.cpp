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
#include "nlinkrl/rl/ppo.hpp"

namespace nlinkrl::cli {
namespace {

PendulumModel model_of(int links) {
  ModelOptions o;
  o.links = links;
  return PendulumModel(o);
}

// One rollout step as the trainer does it: observe, actor + critic, sample, step, reset;
// with_curriculum: the coefficients updated before the step (a schedule that never ends).
void bench_rollout(benchmark::State& st, int links, bool with_curriculum = false) {
  const PendulumModel model = model_of(links);
  PendulumBatch envs(model, 1, 1);
  envs.reset_all();
  ActorCritic policy(model.state_dim(), 64, false, 0.0, 1);
  std::mt19937_64 rng(3);
  std::normal_distribution<float> n(0.0f, 1.0f);
  Eigen::MatrixXf obs, out;
  Eigen::VectorXf value;
  const Curriculum cl(Schedule::from_values(std::vector<double>(links + 1, 1.0), 1000000000L, links));
  SpringDampers sd;
  long t = 0;
  for (auto _ : st) {
    if (with_curriculum) {
      cl.coefficients(t++, sd);
      envs.set_spring_dampers(sd);
    }
    obs = envs.states().transpose().cast<float>();
    policy.actor_forward(obs, out);
    policy.critic_forward(obs, value);
    const double f = std::clamp(static_cast<double>(out(0, 0) + n(rng)), -1.0, 1.0) * model.task().force_max;
    envs.step(&f);
    envs.reset_done();
    benchmark::DoNotOptimize(value.data());
  }
  st.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}

void bench_update(benchmark::State& st, int links, bool autograd) {
  const PendulumModel model = model_of(links);
  ActorCritic policy(model.state_dim(), 64, false, 0.0, 1);
  PpoConfig c;
  const int B = c.batch_size;
  std::mt19937_64 rng(2);
  std::normal_distribution<float> n(0.0f, 1.0f);
  Eigen::MatrixXf obs(model.state_dim(), B);
  std::vector<float> act(B), old(B), adv(B), ret(B);
  for (int i = 0; i < obs.size(); ++i) obs.data()[i] = 0.05f * n(rng);
  for (int i = 0; i < B; ++i) {
    act[i] = n(rng);
    old[i] = -1.0f + 0.1f * n(rng);
    adv[i] = n(rng);
    ret[i] = n(rng);
  }
  FlatAdam adam(policy.params().numel(), 1e-6, c.adam_eps);  // tiny steps: the batch stays valid
  Eigen::VectorXf grad;
  for (auto _ : st) {
    if (autograd)
      ppo_gradient_autograd(policy, obs, act.data(), old.data(), adv.data(), ret.data(), c, grad);
    else
      ppo_gradient(policy, obs, act.data(), old.data(), adv.data(), ret.data(), c, grad);
    const double coef = c.max_grad_norm / (grad.norm() + 1e-6);
    if (coef < 1.0) grad *= static_cast<float>(coef);
    adam.step(policy.params().data_ptr<float>(), grad.data());
  }
  st.counters["us_per_update"] = benchmark::Counter(static_cast<double>(st.iterations()) * 1e-6,
                                                    benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// One whole evaluation of the paper's protocol with the live actor (no early stop).
void bench_evaluation(benchmark::State& st, int links) {
  const PendulumModel model = model_of(links);
  ActorCritic policy(model.state_dim(), 64, false, 0.0, 1);
  ActorController controller(policy, model.task().force_max);
  const EvalProtocol p = EvalProtocol::from_task(model.task());
  for (auto _ : st) benchmark::DoNotOptimize(evaluate(model, controller, p, 7).passed);
  st.counters["s_per_evaluation"] = benchmark::Counter(static_cast<double>(st.iterations()),
                                                       benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  st.counters["test_steps_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()) * p.n_test * p.n_eval,
                                                       benchmark::Counter::kIsRate);
}

// Environment step with the curriculum's coefficients updated before each step, as training does.
void bench_curriculum(benchmark::State& st, int links, bool with_curriculum) {
  const PendulumModel model = model_of(links);
  PendulumBatch envs(model, 1, 1);
  envs.reset_all();
  std::vector<double> c0(links + 1, 1.0);
  const Curriculum cl(Schedule::from_values(c0, 1000000000L, links));
  SpringDampers sd;
  long t = 0;
  for (auto _ : st) {
    if (with_curriculum) {
      cl.coefficients(t++, sd);
      envs.set_spring_dampers(sd);
    }
    const double f = 0.5;
    envs.step(&f);
    envs.reset_done();
  }
  st.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}

}  // namespace

void register_ppo_benchmarks() {
  for (int links : {1, 2, 3}) {
    register_bench(fmt::format("ppo/rollout/links:{}", links), {{"bench", "rollout"}, {"links", links}, {"copies", 1}},
                   [links](benchmark::State& st) { bench_rollout(st, links); });
  }
  for (bool autograd : {false, true})
    register_bench(fmt::format("ppo/minibatch_update/{}", autograd ? "torch" : "eigen"),
                   {{"bench", "minibatch_update"}, {"backend", autograd ? "torch" : "eigen"}, {"links", 1}, {"batch", 64}},
                   [autograd](benchmark::State& st) { bench_update(st, 1, autograd); });
  for (int links : {1, 2, 3})
    register_bench(fmt::format("ppo/evaluation/links:{}", links), {{"bench", "evaluation"}, {"links", links}},
                   [links](benchmark::State& st) { bench_evaluation(st, links); });
  for (int links : {1, 3})
    for (bool cl : {false, true})
      register_bench(fmt::format("curriculum/env_step/links:{}/{}", links, cl ? "with" : "without"),
                     {{"bench", "curriculum"}, {"step", "env"}, {"links", links}, {"curriculum", cl}},
                     [links, cl](benchmark::State& st) { bench_curriculum(st, links, cl); });
  // The same cost against a whole rollout step (actor, critic, sampling, env), as in training.
  for (int links : {1, 3})
    for (bool cl : {false, true})
      register_bench(fmt::format("curriculum/rollout_step/links:{}/{}", links, cl ? "with" : "without"),
                     {{"bench", "curriculum"}, {"step", "rollout"}, {"links", links}, {"curriculum", cl}},
                     [links, cl](benchmark::State& st) { bench_rollout(st, links, cl); });
}

}  // namespace nlinkrl::cli
