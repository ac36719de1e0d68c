// The test protocol of paper 2.3, all tests as one batch: n_test tests of n_eval steps from
// states uniform in +-x_init, no termination, deterministic controller. Test error
// e = max_{i >= 3/4 n_eval} ||q_i||_inf over the positions (or the full state: TestError);
// a test whose full state blows up fails at once (the rule itself: TestJudge).
// The evaluation passes when `required` tests (default all) have e < chi_test.
#pragma once

#include <cstdint>
#include <vector>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/env/spring_dampers.hpp"
#include "nlinkrl/eval/controller.hpp"
#include "nlinkrl/eval/sensor_actuator.hpp"
#include "nlinkrl/eval/test_error.hpp"

namespace nlinkrl {

struct EvalProtocol {
  int n_test = 50;                   // tests per evaluation (the paper's 1-link value; of(): per N)
  int n_eval = 5000;                 // 100 s at h = 0.02 s (the paper's test length)
  double x_init = TaskParams{}.x_init;
  double max_test_error = TaskParams{}.max_test_error;  // chi_test
  int required = 0;             // 0 = all
  double blowup = 100.0;        // ||[q, qdot]||_inf above this (or non-finite) fails at once
  TestError test_error = TestError::kPositions;  // what e is taken over (the paper: q)
  bool stop_early = false;      // stop as soon as the evaluation can no longer pass
  // Observation noise and quantisation, actuation delay and lag (eval/sensor_actuator.hpp);
  // off by default: the paper's protocol.
  SensorActuator sensor;

  // The paper's protocol for this system: its task's x_init and chi_test, n_test for its N.
  static EvalProtocol of(const PendulumModel& model);
  // n_test of DESIGN's task table: 50 for 1 and 2 links, 70 from 3 on.
  static int default_n_test(int links);
  int required_passes() const { return required > 0 ? required : n_test; }
};

struct EvalResult {
  int tests = 0;
  int passed = 0;
  int failed = 0;                  // known failures (blow-up, or error above chi_test)
  bool pass = false;
  bool stopped_early = false;
  int steps = 0;                   // steps simulated
  std::vector<double> errors;      // per test e; +inf blown up; NaN not finished (early stop)
  std::vector<std::uint8_t> blew_up;
};

// Initial states come from a PendulumBatch seeded with `seed` (reset_all), so the same
// seed gives the same tests for any controller. The model is always the one given: callers
// pass the unassisted system (no spring-dampers) for the paper's protocol.
EvalResult evaluate(const PendulumModel& model, Controller& controller, const EvalProtocol& protocol,
                    std::uint64_t seed);
// Those initial states, one row per test.
Eigen::MatrixXd test_initial_states(const PendulumModel& model, const EvalProtocol& protocol, std::uint64_t seed);

// The same protocol from given initial states (one row per test), e.g. a zone cell's. With
// observation noise, test k's noise is random_stream(noise_seed, sensor_noise_stream(k))
// (evaluate() passes its seed); without, noise_seed is not used.
EvalResult evaluate_from(const PendulumModel& model, Controller& controller,
                         const EvalProtocol& protocol, const Eigen::MatrixXd& initial_states,
                         std::uint64_t noise_seed = 0);

}  // namespace nlinkrl
