// nlinkrl eval: the paper's test protocol (2.3) on a policy file; the system and thresholds
// come from the file's metadata, flags may override them.
#include <cmath>
#include <memory>
#include <random>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/eval/test_judge.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/util/atomic_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"
#include "nlinkrl/util/same_file.hpp"

namespace nlinkrl::cli {
namespace {

struct EvalFlags {
  std::string policy, dump_actions, test_error, trace;
  int tests = 0, n_eval = EvalProtocol{}.n_eval, required = 0, dump_count = 64, trace_test = 0;
  std::uint64_t seed = 12345;
  double max_test_error = 0, x_init = 0;
  ModelOptions model;
  SensorFlags sensor;
  bool json = false, torchscript = false;
};

// One test's trajectory: time, state and force per step, from its initial state to n_eval
// steps or the step it blew up (judged by TestJudge, as the evaluation does), so a failure
// can be looked at.
// With sensors or an actuator (--obs-noise ...), `force` is the force applied to the cart and
// `command` the controller's output; test `test`'s noise is the evaluation's.
std::string trace_csv(const PendulumModel& model, Controller& controller, const Eigen::RowVectorXd& start,
                      const EvalProtocol& p, std::uint64_t seed, int test) {
  PendulumBatch one(model, 1);
  one.states().row(0) = start;
  const TestJudge judge(p, model.state_dim());
  TestRecord record;
  const bool sensed = p.sensor.active();
  SensorActuatorBatch sensor(p.sensor, model.state_dim(), 1, model.dt());
  sensor.start(0, seed, static_cast<std::uint64_t>(test));
  std::string csv = "t";
  for (const auto& n : model.state_names()) csv += "," + n;
  csv += sensed ? ",force,command\n" : ",force\n";
  Eigen::VectorXd f(1);
  for (int step = 0;; ++step) {
    controller.forces(sensed ? sensor.observe(one.states()) : one.states(), f);
    const double applied = sensed ? sensor.actuate(f)[0] : f[0];
    csv += fmt::format("{:.2f}", step * model.dt());
    for (int c = 0; c < one.states().cols(); ++c) csv += fmt::format(",{:.9g}", one.states()(0, c));
    csv += sensed ? fmt::format(",{:.9g},{:.9g}\n", applied, f[0]) : fmt::format(",{:.9g}\n", f[0]);
    if (step == p.n_eval || record.blew_up) break;
    one.integrate(&applied);
    judge.judge(one.states(), 0, record);
  }
  return csv;
}

int run_eval(const EvalFlags& f, const CLI::App& app) {
  use_threads(1);
  refuse_output_overwriting({{"the policy", f.policy}}, {{"--dump-actions", f.dump_actions}, {"--trace", f.trace}});
  LoadedPolicy loaded = load_policy(f.policy);
  auto [mo, task, n_test] = policy_system(loaded.meta, f.model, app);
  if (app.count("--max-test-error")) task.max_test_error = f.max_test_error;
  if (app.count("--x-init")) task.x_init = f.x_init;
  if (app.count("--tests")) n_test = f.tests;
  // Caps: the tests' states and errors are held in memory, and each test runs n_eval steps.
  if (n_test < 1 || n_test > 1000000) throw UserError(fmt::format("--tests must be in 1..1000000, got {}", n_test));
  if (app.count("--required") && (f.required < 1 || f.required > n_test))
    throw UserError(fmt::format("--required must be in 1..{} (the number of tests), got {}", n_test, f.required));
  if (f.n_eval < 4 || f.n_eval > 10000000)
    throw UserError(fmt::format("--n-eval must be in 4..10000000 steps, got {}", f.n_eval));
  if (f.dump_count < 1 || f.dump_count > 1000000)
    throw UserError(fmt::format("--dump-count must be in 1..1000000, got {}", f.dump_count));
  const PendulumModel model(mo, task);
  const SensorActuator sensor = sensor_from_flags(f.sensor, model.state_dim());
  PolicyController pc =
      make_policy_controller(loaded, f.torchscript ? ForwardPath::kTorchScript : ForwardPath::kFast);
  Controller& controller = *pc.controller;

  if (!f.dump_actions.empty()) {
    // A fixed batch of states (uniform in +-4 x_init from --seed) and the forces for them.
    std::mt19937_64 rng(f.seed);
    Eigen::MatrixXd states(f.dump_count, model.state_dim());
    for (int i = 0; i < states.size(); ++i) states.data()[i] = uniform(rng, -4 * task.x_init, 4 * task.x_init);
    Eigen::VectorXd forces;
    controller.forces(states, forces);
    std::string csv;
    for (const auto& n : model.state_names()) csv += n + ",";
    csv += "force\n";
    for (int r = 0; r < states.rows(); ++r) {
      for (int c = 0; c < states.cols(); ++c) csv += fmt::format("{:.17g},", states(r, c));
      csv += fmt::format("{:.9g}\n", forces[r]);
    }
    write_file_atomic(f.dump_actions, csv);
  }

  EvalProtocol p = EvalProtocol::of(model);
  p.n_test = n_test;
  p.n_eval = f.n_eval;
  p.required = f.required;
  p.sensor = sensor;
  if (p.required > p.n_test) throw UserError(fmt::format("--required ({}) exceeds --tests ({})", p.required, p.n_test));
  p.test_error = policy_test_error(loaded.meta, f.test_error, app);  // after the input checks: bad input stays one line
  const Eigen::MatrixXd starts = test_initial_states(model, p, f.seed);
  if (!f.trace.empty()) {
    if (f.trace_test < 1 || f.trace_test > p.n_test)
      throw UserError(fmt::format("--trace-test must be in 1..{} (the number of tests), got {}", p.n_test, f.trace_test));
    write_file_atomic(f.trace, trace_csv(model, controller, starts.row(f.trace_test - 1), p, f.seed, f.trace_test - 1));
  }
  const EvalResult r = evaluate_from(model, controller, p, starts, f.seed);
  if (f.json) {
    nlohmann::json errors = nlohmann::json::array();
    for (double e : r.errors) errors.push_back(std::isfinite(e) ? nlohmann::json(e) : nlohmann::json(nullptr));
    nlohmann::json j = {{"policy", f.policy}, {"system", model.describe()}, {"tests", r.tests},
                        {"passed", r.passed}, {"required", p.required_passes()}, {"pass", r.pass},
                        {"forward", pc.description}, {"max_test_error", task.max_test_error},
                        {"test_error", test_error_name(p.test_error)}, {"n_eval", p.n_eval}, {"seed", f.seed},
                        {"sensor_actuator", p.sensor.to_json()}, {"errors", errors}};
    fmt::print("{}\n", j.dump());
  } else {
    fmt::print("{}: {} ({} tests of {} steps, chi_test = {:g}, test_error = {}, seed {})\n", f.policy,
               model.describe(), r.tests, p.n_eval, task.max_test_error, test_error_name(p.test_error), f.seed);
    fmt::print("  {}\n", pc.description);
    if (p.sensor.active()) fmt::print("  sensors and actuator: {}\n", p.sensor.describe(model.dt()));
    for (int k = 0; k < r.tests; ++k) {
      const bool ok = std::isfinite(r.errors[k]) && r.errors[k] < task.max_test_error;
      fmt::print("  test {:>3}: e = {:<12} {}\n", k + 1,
                 r.blew_up[k] ? std::string("blew up") : fmt::format("{:.6g}", r.errors[k]), ok ? "pass" : "FAIL");
    }
    fmt::print("passed {}/{} (required {}): {}\n", r.passed, r.tests, p.required_passes(), r.pass ? "PASS" : "FAIL");
  }
  return 0;
}

}  // namespace

void add_eval(CLI::App& root, Runner& run) {
  auto f = std::make_shared<EvalFlags>();
  auto* app = root.add_subcommand("eval", "run the paper's evaluation protocol on a policy file");
  app->add_option("policy", f->policy, "TorchScript policy file (policy.pt)")->required();
  app->add_option("--tests", f->tests, "number of tests (default: n_test of the policy's task)");
  app->add_option("--seed", f->seed, "seed of the tests' initial states")->capture_default_str();
  app->add_option("--n-eval", f->n_eval, "steps per test")->capture_default_str();
  app->add_option("--required", f->required, "tests that must pass (default all)");
  app->add_option("--max-test-error", f->max_test_error, "chi_test (default from the policy)");
  app->add_option("--x-init", f->x_init, "initial states uniform in +-x_init (default from the policy)");
  add_test_error_option(*app, f->test_error, "(default: the policy's)");
  add_model_options(*app, f->model, false);
  add_sensor_options(*app, f->sensor);
  app->add_flag("--json", f->json, "one JSON object instead of the table");
  app->add_flag("--torchscript", f->torchscript,
                "run the TorchScript module even for nlinkrl policy files (slower; for checks)");
  app->add_option("--dump-actions", f->dump_actions, "write states and forces of a fixed batch as CSV");
  app->add_option("--dump-count", f->dump_count, "states in the --dump-actions batch")
      ->capture_default_str()
      ->needs(app->get_option("--dump-actions"));  // refused, not ignored, without it
  app->add_option("--trace", f->trace, "write the trajectory of test --trace-test as CSV (t, state, force per step)");
  app->add_option("--trace-test", f->trace_test, "the test --trace writes, 1..tests (as numbered in the table)")
      ->needs(app->get_option("--trace"));
  app->get_option("--trace")->needs(app->get_option("--trace-test"));
  app->callback([f, app, &run] { run = [f, app] { return run_eval(*f, *app); }; });
}

}  // namespace nlinkrl::cli
