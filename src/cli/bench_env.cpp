// Environment throughput: nlinkrl's batch (K = 1, 64) and, when built with Debian's
// libmujoco-dev, MuJoCo on the same model with the same RK4 and substeps, in the same run.
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <unistd.h>

#include "bench.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/env/mujoco_xml.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/random.hpp"

#ifdef NLINKRL_HAVE_MUJOCO
#include <mujoco/mujoco.h>
#endif

namespace nlinkrl::cli {
namespace {

// A fixed stream of forces within +-f_cart, as a policy would produce.
std::vector<double> random_forces(int count, double f_max) {
  std::mt19937_64 rng(7);
  std::vector<double> f(count);
  for (auto& v : f) v = uniform(rng, -f_max, f_max);
  return f;
}

void bench_nlinkrl(benchmark::State& st, int links, int copies, const std::string& integrator) {
  ModelOptions mo;
  mo.links = links;
  mo.integrator = integrator;
  PendulumModel model(mo);
  PendulumBatch batch(model, copies, 1);
  batch.reset_all();
  constexpr int kForceRows = 256;
  const auto forces = random_forces(kForceRows * copies, model.task().force_max);
  int row = 0;
  for (auto _ : st) {
    batch.step(forces.data() + static_cast<size_t>(row) * copies);
    batch.reset_done();
    row = (row + 1) % kForceRows;
  }
  st.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()) * copies,
                                                  benchmark::Counter::kIsRate);
  if (model.integrator() == Integrator::kRk4)
    st.counters["rk4_steps_per_s"] = benchmark::Counter(
        static_cast<double>(st.iterations()) * copies * model.substeps(), benchmark::Counter::kIsRate);
}

#ifdef NLINKRL_HAVE_MUJOCO
void bench_mujoco(benchmark::State& st, int links) {
  ModelOptions mo;
  mo.links = links;
  PendulumModel model(mo);
  const std::string path = fmt::format("/tmp/nlinkrl-bench-mujoco-{}-{}.xml", links, ::getpid());
  write_file_atomic(path, mujoco_xml(model));
  char error[1000] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  std::remove(path.c_str());
  if (m == nullptr) {
    st.SkipWithError(fmt::format("MuJoCo could not load the model: {}", error).c_str());
    return;
  }
  mjData* d = mj_makeData(m);
  constexpr int kForceRows = 256;
  const auto forces = random_forces(kForceRows, model.task().force_max);
  const int substeps = model.substeps();
  int row = 0, t = 0;
  for (auto _ : st) {
    d->ctrl[0] = forces[row];
    for (int s = 0; s < substeps; ++s) mj_step(m, d);
    row = (row + 1) % kForceRows;
    if (++t == 200) {  // keep the state bounded, as the batch's resets do
      mj_resetData(m, d);
      t = 0;
    }
  }
  st.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(st.iterations()),
                                                  benchmark::Counter::kIsRate);
  st.counters["rk4_steps_per_s"] = benchmark::Counter(
      static_cast<double>(st.iterations()) * substeps, benchmark::Counter::kIsRate);
  mj_deleteData(d);
  mj_deleteModel(m);
}
#endif

}  // namespace

void register_env_benchmarks() {
  for (int links : {1, 2, 3}) {
    const int substeps = PendulumModel::default_substeps(links);
    for (int copies : {1, 64, 1024}) {
      register_bench(fmt::format("env/nlinkrl/links:{}/copies:{}", links, copies),
                     {{"bench", "env"}, {"impl", "nlinkrl"}, {"links", links}, {"copies", copies},
                      {"substeps", substeps}, {"threads", 1}},
                     [links, copies](benchmark::State& st) { bench_nlinkrl(st, links, copies, "rk4"); });
    }
    // One implicit step per 0.02 s (docs/physics.md): Newton iterations instead of substeps.
    register_bench(fmt::format("env/nlinkrl-generalized-alpha/links:{}/copies:1", links),
                   {{"bench", "env"}, {"impl", "nlinkrl"}, {"integrator", "generalized-alpha"},
                    {"links", links}, {"copies", 1}, {"substeps", 1}, {"threads", 1}},
                   [links](benchmark::State& st) { bench_nlinkrl(st, links, 1, "generalized-alpha"); });
#ifdef NLINKRL_HAVE_MUJOCO
    register_bench(fmt::format("env/mujoco/links:{}", links),
                   {{"bench", "env"}, {"impl", "mujoco-" + std::string(mj_versionString())},
                    {"links", links}, {"copies", 1}, {"substeps", substeps}, {"threads", 1}},
                   [links](benchmark::State& st) { bench_mujoco(st, links); });
#endif
  }
}

}  // namespace nlinkrl::cli
