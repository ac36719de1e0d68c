#include "nlinkrl/eval/evaluator.hpp"

#include <cmath>
#include <limits>
#include <memory>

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
  const int n = static_cast<int>(initial_states.rows());
  if (n < 1 || initial_states.cols() != model.state_dim())
    throw UserError(fmt::format("evaluation needs states with {} columns", model.state_dim()));
  const TestJudge judge(protocol, model.state_dim());
  protocol.sensor.validate(model.state_dim());
  const int required = protocol.required > 0 ? protocol.required : n;

  PendulumBatch batch(model, n);
  batch.states() = initial_states;
  EvalResult r;
  r.tests = n;
  std::vector<TestRecord> tests(n);
  Eigen::VectorXd f(n);
  // Sensors and actuator only when set: off, the loop is the paper's, bit for bit.
  const bool sensed = protocol.sensor.active();
  std::unique_ptr<SensorActuatorBatch> sensor;
  if (sensed) {
    sensor = std::make_unique<SensorActuatorBatch>(protocol.sensor, model.state_dim(), n, model.dt());
    for (int k = 0; k < n; ++k) sensor->start(k, noise_seed, static_cast<std::uint64_t>(k));
  }

  for (int step = 1; step <= protocol.n_eval; ++step) {
    if (sensed) {
      controller.forces(sensor->observe(batch.states()), f);
      batch.integrate(sensor->actuate(f).data());
    } else {
      controller.forces(batch.states(), f);
      batch.integrate(f.data());
    }
    r.steps = step;
    auto& s = batch.states();
    for (int k = 0; k < n; ++k) {
      if (tests[k].blew_up) continue;
      // A test that failed on its error keeps running (its e is reported); one that blew up stops.
      if (judge.judge(s, k, tests[k])) ++r.failed;
      if (tests[k].blew_up) s.row(k).setZero();  // park it at the equilibrium: cheap, and ignored from now on
    }
    if (protocol.stop_early && n - r.failed < required) {
      r.stopped_early = step < protocol.n_eval;
      break;
    }
  }
  for (const TestRecord& t : tests) {
    r.passed += judge.passed(t);
    r.errors.push_back(judge.finished(t) ? t.error : std::numeric_limits<double>::quiet_NaN());
    r.blew_up.push_back(t.blew_up);
  }
  r.pass = r.passed >= required;
  return r;
}

}  // namespace nlinkrl
