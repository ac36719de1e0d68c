#include "nlinkrl/eval/evaluator.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

EvalProtocol EvalProtocol::from_task(const TaskParams& task) {
  EvalProtocol p;
  p.n_test = task.n_test;
  p.x_init = task.x_init;
  p.max_test_error = task.max_test_error;
  return p;
}

EvalResult evaluate(const PendulumModel& model, Controller& controller, const EvalProtocol& protocol,
                    std::uint64_t seed) {
  if (protocol.n_test < 1) throw UserError(fmt::format("n_test must be >= 1, got {}", protocol.n_test));
  TaskParams task = model.task();
  task.x_init = protocol.x_init;
  const PendulumModel test_model(model.options(), task);
  PendulumBatch batch(test_model, protocol.n_test, seed);
  batch.reset_all();
  return evaluate_from(model, controller, protocol, batch.states());
}

EvalResult evaluate_from(const PendulumModel& model, Controller& controller,
                         const EvalProtocol& protocol, const Eigen::MatrixXd& initial_states) {
  const int n = static_cast<int>(initial_states.rows());
  if (n < 1 || initial_states.cols() != model.state_dim())
    throw UserError(fmt::format("evaluation needs states with {} columns", model.state_dim()));
  if (protocol.n_eval < 4) throw UserError(fmt::format("n_eval must be >= 4, got {}", protocol.n_eval));
  const int required = protocol.required > 0 ? protocol.required : n;

  PendulumBatch batch(model, n);
  batch.states() = initial_states;
  EvalResult r;
  r.tests = n;
  r.errors.assign(n, 0.0);
  r.blew_up.assign(n, 0);
  std::vector<std::uint8_t> failed(n, 0);
  Eigen::VectorXd f(n);
  const int tail_start = (3 * protocol.n_eval + 3) / 4;  // first step i >= 3/4 n_eval
  const int d = model.state_dim();

  for (int step = 1; step <= protocol.n_eval; ++step) {
    controller.forces(batch.states(), f);
    batch.integrate(f.data());
    r.steps = step;
    auto& s = batch.states();
    for (int k = 0; k < n; ++k) {
      if (r.blew_up[k]) continue;
      double norm = 0;
      bool finite = true;
      for (int i = 0; i < d; ++i) {
        const double v = std::abs(s(k, i));
        finite = finite && std::isfinite(v);
        norm = std::max(norm, v);
      }
      if (!finite || norm > protocol.blowup) {
        if (!failed[k]) ++r.failed;
        failed[k] = r.blew_up[k] = 1;
        r.errors[k] = std::numeric_limits<double>::infinity();
        s.row(k).setZero();  // park it at the equilibrium: cheap, and it is ignored from now on
        continue;
      }
      if (step >= tail_start) {
        r.errors[k] = std::max(r.errors[k], norm);
        if (!failed[k] && r.errors[k] >= protocol.max_test_error) {
          failed[k] = 1;  // the max can only grow: this test has failed
          ++r.failed;
        }
      }
    }
    if (protocol.stop_early && n - r.failed < required) {
      r.stopped_early = step < protocol.n_eval;
      break;
    }
  }
  r.passed = 0;
  for (int k = 0; k < n; ++k) {
    if (!failed[k] && r.steps == protocol.n_eval) ++r.passed;
    if (!failed[k] && r.steps < protocol.n_eval) r.errors[k] = std::numeric_limits<double>::quiet_NaN();
  }
  r.pass = r.passed >= required;
  return r;
}

}  // namespace nlinkrl
