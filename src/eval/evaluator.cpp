#include "nlinkrl/eval/evaluator.hpp"

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include <fmt/format.h>

#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/test_judge.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

EvalProtocol EvalProtocol::of(const PendulumModel& model) {
  EvalProtocol p;
  p.n_test = default_n_test(model.links());
  p.x_init = model.task().x_init;
  p.max_test_error = model.task().max_test_error;
  return p;
}

int EvalProtocol::default_n_test(int links) { return links >= 3 ? 70 : 50; }

Eigen::MatrixXd test_initial_states(const PendulumModel& model, const EvalProtocol& protocol, std::uint64_t seed) {
  if (protocol.n_test < 1) throw UserError(fmt::format("n_test must be >= 1, got {}", protocol.n_test));
  TaskParams task = model.task();
  task.x_init = protocol.x_init;
  const PendulumModel test_model(model.options(), task);
  PendulumBatch batch(test_model, protocol.n_test, seed);
  batch.reset_all();
  return batch.states();
}

EvalResult evaluate(const PendulumModel& model, Controller& controller, const EvalProtocol& protocol,
                    std::uint64_t seed) {
  return evaluate_from(model, controller, protocol, test_initial_states(model, protocol, seed), seed);
}

EvalResult evaluate_from(const PendulumModel& model, Controller& controller,
                         const EvalProtocol& protocol, const Eigen::MatrixXd& initial_states,
                         std::uint64_t noise_seed) {
  return evaluate_sets(model, controller, protocol, initial_states, {static_cast<int>(initial_states.rows())},
                       noise_seed).front();
}

namespace {

// One set of evaluate_sets: its rows, how many must pass, whether it still runs, its result.
struct TestSet {
  int first = 0, size = 0, required = 0;
  bool running = true;
  EvalResult r;
};

std::vector<TestSet> split_sets(const std::vector<int>& sizes, int rows, int required, std::vector<int>& set_of) {
  std::vector<TestSet> sets;
  set_of.assign(rows, 0);
  int first = 0;
  for (int size : sizes) {
    if (size < 1 || first + size > rows) throw UserError("evaluation sets do not add up to the initial states");
    TestSet t;
    t.first = first;
    t.size = size;
    t.required = required > 0 ? required : size;
    t.r.tests = size;
    for (int k = first; k < first + size; ++k) set_of[k] = static_cast<int>(sets.size());
    sets.push_back(t);
    first += size;
  }
  if (first != rows) throw UserError("evaluation sets do not add up to the initial states");
  return sets;
}

// After a step: a set that can no longer pass stops (as it would alone), and the sets after it
// are not needed; the rows of both are parked at the equilibrium (cheap, ignored from now on).
// Returns the index of the last set still reported; `any_running` whether one still runs.
int stop_decided_sets(std::vector<TestSet>& sets, int last_set, int step, const EvalProtocol& protocol,
                      Eigen::MatrixXd& states, bool& any_running) {
  any_running = false;
  for (int g = 0; g <= last_set; ++g) {
    TestSet& t = sets[g];
    if (!t.running) continue;
    t.r.steps = step;
    if (protocol.stop_early && t.size - t.r.failed < t.required) {
      t.r.stopped_early = step < protocol.n_eval;
      for (int later = g; later <= last_set; ++later) {
        sets[later].running = false;
        states.middleRows(sets[later].first, sets[later].size).setZero();
      }
      return g;
    }
    any_running = true;
  }
  return last_set;
}

}  // namespace

std::vector<EvalResult> evaluate_sets(const PendulumModel& model, Controller& controller, const EvalProtocol& protocol,
                                      const Eigen::MatrixXd& initial_states, const std::vector<int>& set_sizes,
                                      std::uint64_t noise_seed) {
  const int n = static_cast<int>(initial_states.rows());
  if (n < 1 || initial_states.cols() != model.state_dim())
    throw UserError(fmt::format("evaluation needs states with {} columns", model.state_dim()));
  const TestJudge judge(protocol, model.state_dim());
  protocol.sensor.validate(model.state_dim());
  std::vector<int> set_of;
  std::vector<TestSet> sets = split_sets(set_sizes, n, protocol.required, set_of);
  int last_set = static_cast<int>(sets.size()) - 1;  // the sets reported: up to the first that fails

  PendulumBatch batch(model, n);
  batch.states() = initial_states;
  std::vector<TestRecord> tests(n);
  Eigen::VectorXd f(n);
  // Sensors and actuator only when set: off, the loop is the paper's, bit for bit.
  const bool sensed = protocol.sensor.active();
  std::unique_ptr<SensorActuatorBatch> sensor;
  if (sensed) {
    sensor = std::make_unique<SensorActuatorBatch>(protocol.sensor, model.state_dim(), n, model.dt());
    for (int k = 0; k < n; ++k) sensor->start(k, noise_seed, static_cast<std::uint64_t>(k - sets[set_of[k]].first));
  }
  bool any_running = true;
  for (int step = 1; step <= protocol.n_eval && any_running; ++step) {
    if (sensed) {
      controller.forces(sensor->observe(batch.states()), f);
      batch.integrate(sensor->actuate(f).data());
    } else {
      controller.forces(batch.states(), f);
      batch.integrate(f.data());
    }
    auto& s = batch.states();
    for (int k = 0; k < n; ++k) {
      TestSet& t = sets[set_of[k]];
      if (!t.running || tests[k].blew_up) continue;
      // A test that failed on its error keeps running (its e is reported); one that blew up stops.
      if (judge.judge(s, k, tests[k])) ++t.r.failed;
      if (tests[k].blew_up) s.row(k).setZero();  // park it at the equilibrium: cheap, and ignored from now on
    }
    last_set = stop_decided_sets(sets, last_set, step, protocol, s, any_running);
  }
  std::vector<EvalResult> out;
  for (int g = 0; g <= last_set; ++g) {
    TestSet& t = sets[g];
    for (int k = t.first; k < t.first + t.size; ++k) {
      t.r.passed += judge.passed(tests[k]);
      t.r.errors.push_back(judge.finished(tests[k]) ? tests[k].error : std::numeric_limits<double>::quiet_NaN());
      t.r.blew_up.push_back(tests[k].blew_up);
    }
    t.r.pass = t.r.passed >= t.required;
    out.push_back(std::move(t.r));
  }
  return out;
}

}  // namespace nlinkrl
