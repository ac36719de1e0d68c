// Sensors and actuator in the 2.3 evaluation (eval/sensor_actuator.hpp): a delay of d periods
// shifts the force sequence by d steps, a lag is the first-order filter it says, sigma 0 and
// quantum 0 are the evaluation without them bit for bit, noise is a function of the seed, the
// zone loop gives evaluate_from's results under them too, and LQR suffers from a 3-period
// delay; the flags of eval, zone and animate reject bad values in one line with exit 2.
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "linear_controller.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/eval/lqr.hpp"
#include "nlinkrl/eval/sensor_actuator.hpp"
#include "nlinkrl/eval/stability_zone.hpp"
#include "nlinkrl/io/policy_controller.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/threads.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;

namespace {

// Records what a controller was shown and what it answered, step by step (one row).
class SensorTestRecorder : public Controller {
 public:
  explicit SensorTestRecorder(Controller& inner) : inner_(inner) {}
  void forces(const Eigen::MatrixXd& states, Eigen::VectorXd& f) override {
    inner_.forces(states, f);
    seen.push_back(states.row(0));
    commands.push_back(f[0]);
  }
  std::vector<Eigen::RowVectorXd> seen;
  std::vector<double> commands;

 private:
  Controller& inner_;
};

EvalProtocol sensor_test_protocol(const PendulumModel& model, int tests, int steps) {
  EvalProtocol p = EvalProtocol::of(model);
  p.n_test = tests;
  p.n_eval = steps;
  return p;
}

bool sensor_test_same(const EvalResult& a, const EvalResult& b) {
  if (a.errors.size() != b.errors.size() || a.passed != b.passed || a.blew_up != b.blew_up) return false;
  for (size_t i = 0; i < a.errors.size(); ++i)
    if (!(a.errors[i] == b.errors[i] || (std::isnan(a.errors[i]) && std::isnan(b.errors[i])))) return false;
  return true;
}

}  // namespace

TEST_CASE("sensor: a delay of d periods shifts a linear controller's forces by d steps", "[sensor]") {
  // Constructed states: row r at step t is (t + 1)(r + 1) on x and 0.5 on phi1; with K = (2, 4,
  // 0, 0) the command is -(2 (t + 1)(r + 1) + 2) N, as hand-computed below.
  const int d_state = 4, rows = 2, steps = 8;
  Eigen::RowVectorXd K = Eigen::RowVectorXd::Zero(d_state);
  K << 2, 4, 0, 0;
  LinearController lin(K, 1e9);
  auto command = [](int t, int r) { return -(2.0 * (t + 1) * (r + 1) + 2.0); };
  for (int d = 0; d <= SensorActuator::kMaxDelay; ++d) {
    INFO("delay " << d);
    SensorActuator sa;
    sa.delay = d;
    SensorActuatorBatch sab(sa, d_state, rows, 0.02);
    for (int r = 0; r < rows; ++r) sab.start(r, 1, r);
    Eigen::MatrixXd s = Eigen::MatrixXd::Zero(rows, d_state);
    Eigen::VectorXd f;
    for (int t = 0; t < steps; ++t) {
      for (int r = 0; r < rows; ++r) {
        s(r, 0) = (t + 1) * (r + 1);
        s(r, 1) = 0.5;
      }
      const Eigen::MatrixXd& seen = sab.observe(s);
      CHECK(seen == s);  // no noise, no quantum: the state itself
      lin.forces(seen, f);
      for (int r = 0; r < rows; ++r) CHECK(f[r] == command(t, r));
      const Eigen::VectorXd applied = sab.actuate(f);
      for (int r = 0; r < rows; ++r) CHECK(applied[r] == (t < d ? 0.0 : command(t - d, r)));
    }
    // A restarted row has an empty delay line again: 0 N for d more steps.
    sab.start(1, 1, 7);
    for (int t = 0; t < d; ++t) {
      f.setConstant(5.0);
      CHECK(sab.actuate(f)[1] == 0.0);
    }
  }
}

TEST_CASE("sensor: the actuator lag is the first-order filter applied += h/tau (cmd - applied)", "[sensor]") {
  SensorActuator sa;
  sa.lag = 0.1;  // h / tau = 0.2
  SensorActuatorBatch sab(sa, 4, 1, 0.02);
  sab.start(0, 1, 0);
  Eigen::VectorXd cmd = Eigen::VectorXd::Constant(1, 10.0);
  for (int t = 1; t <= 20; ++t) CHECK(sab.actuate(cmd)[0] == Approx(10.0 * (1 - std::pow(0.8, t))).epsilon(1e-12));
  // With a delay of 2 on top: 0 N for two steps, then the same filter.
  sa.delay = 2;
  SensorActuatorBatch both(sa, 4, 1, 0.02);
  both.start(0, 1, 0);
  CHECK(both.actuate(cmd)[0] == 0.0);
  CHECK(both.actuate(cmd)[0] == 0.0);
  CHECK(both.actuate(cmd)[0] == Approx(2.0));
  CHECK(both.actuate(cmd)[0] == Approx(3.6));
  // tau at or below h: no lag at all.
  sa.delay = 0;
  sa.lag = 0.02;
  SensorActuatorBatch none(sa, 4, 1, 0.02);
  none.start(0, 1, 0);
  CHECK(none.actuate(cmd)[0] == 10.0);
}

TEST_CASE("sensor: evaluate_from under a delay is the plant driven by the shifted commands", "[sensor]") {
  const PendulumModel model(ModelOptions{});  // 1 link
  const LqrDesign lqr = design_lqr(model);
  for (int d : {1, 3}) {
    INFO("delay " << d);
    LinearController lin(lqr.K, model.task().force_max);
    SensorTestRecorder rec(lin);
    EvalProtocol p = sensor_test_protocol(model, 1, 60);
    p.sensor.delay = d;
    const Eigen::MatrixXd start = test_initial_states(model, p, 3);
    evaluate_from(model, rec, p, start, 3);
    REQUIRE(rec.seen.size() == 60);
    // Replay: 0 N for d steps, then the command of d steps before; the controller saw these states.
    PendulumBatch replay(model, 1);
    replay.states() = start;
    int differ = 0;
    for (int t = 0; t < 60; ++t) {
      CHECK(rec.seen[t] == replay.states().row(0));
      const double applied = t < d ? 0.0 : rec.commands[t - d];
      differ += applied != rec.commands[t];
      replay.integrate(&applied);
    }
    CHECK(differ > 50);  // the shift is seen: the applied force is not the command
  }
}

TEST_CASE("sensor: sigma 0 and quantum 0 are the evaluation without sensors, bit for bit", "[sensor]") {
  const PendulumModel model(ModelOptions{});
  const LqrDesign lqr = design_lqr(model);
  LinearController lin(lqr.K, model.task().force_max);
  const EvalProtocol off = sensor_test_protocol(model, 12, 2000);
  const EvalResult base = evaluate(model, lin, off, 11);
  for (const std::vector<double>& sigma : {std::vector<double>{0.0}, std::vector<double>{0, 0, 0, 0}}) {
    EvalProtocol zero = off;
    zero.sensor.noise = sigma;
    zero.sensor.quantum = 0;
    CHECK_FALSE(zero.sensor.active());
    CHECK(sensor_test_same(evaluate(model, lin, zero, 11), base));
  }
  // And the sensor path itself, forced on by a lag that does nothing (tau = h): sigma 0 adds
  // nothing and the actuator passes the command through.
  EvalProtocol through = off;
  through.sensor.noise = {0.0};
  through.sensor.lag = model.dt();
  REQUIRE(through.sensor.active());
  CHECK(sensor_test_same(evaluate(model, lin, through, 11), base));
  // ... while a real change does change the result (the comparison can fail).
  EvalProtocol noisy = off;
  noisy.sensor.noise = {1e-2};
  CHECK_FALSE(sensor_test_same(evaluate(model, lin, noisy, 11), base));
}

TEST_CASE("sensor: noise and quantum act per component as asked", "[sensor]") {
  SensorActuator sa;
  sa.noise = {0, 1e-3, 0, 0};  // phi1 only
  SensorActuatorBatch sab(sa, 4, 3, 0.02);
  for (int k = 0; k < 3; ++k) sab.start(k, 9, k);
  Eigen::MatrixXd s = Eigen::MatrixXd::Constant(3, 4, 0.25);
  double sum2 = 0;
  int draws = 0;
  for (int t = 0; t < 400; ++t) {
    const Eigen::MatrixXd seen = sab.observe(s);
    for (int c : {0, 2, 3}) CHECK(seen.col(c) == s.col(c));
    for (int k = 0; k < 3; ++k) {
      sum2 += (seen(k, 1) - 0.25) * (seen(k, 1) - 0.25);
      ++draws;
    }
  }
  CHECK(std::sqrt(sum2 / draws) == Approx(1e-3).epsilon(0.1));  // 1200 draws: within 10 %
  SensorActuator q;
  q.quantum = 2 * M_PI / 4096;
  SensorActuatorBatch qb(q, 4, 1, 0.02);
  qb.start(0, 1, 0);
  Eigen::MatrixXd one(1, 4);
  one << 0.0123, -0.4567, 1.0e-4, 3.3;
  const Eigen::MatrixXd seen = qb.observe(one);
  for (int c = 0; c < 4; ++c) {
    const double steps = seen(0, c) / q.quantum;
    CHECK(std::fabs(steps - std::round(steps)) < 1e-9);          // a multiple of the step
    CHECK(std::fabs(seen(0, c) - one(0, c)) <= q.quantum / 2);   // the nearest one
  }
  CHECK(seen(0, 2) == 0.0);  // below half a step
}

TEST_CASE("sensor: an evaluation with noise is a function of its seed", "[sensor]") {
  const PendulumModel model(ModelOptions{});
  const LqrDesign lqr = design_lqr(model);
  LinearController lin(lqr.K, model.task().force_max);
  EvalProtocol p = sensor_test_protocol(model, 10, 1500);
  p.sensor.noise = {2e-2};
  p.sensor.quantum = 1e-3;
  const Eigen::MatrixXd starts = test_initial_states(model, p, 5);
  const EvalResult a = evaluate_from(model, lin, p, starts, 5);
  const EvalResult b = evaluate_from(model, lin, p, starts, 5);
  const EvalResult other = evaluate_from(model, lin, p, starts, 6);
  CHECK(sensor_test_same(a, b));
  CHECK_FALSE(sensor_test_same(a, other));  // the same starts, another seed's noise
  for (size_t k = 0; k < a.errors.size(); ++k) CHECK(a.errors[k] != other.errors[k]);
  // evaluate() seeds the noise with its own seed.
  CHECK(sensor_test_same(evaluate(model, lin, p, 5), a));
  // A test's noise does not depend on the others in its batch: the first four alone give their errors.
  const EvalResult alone = evaluate_from(model, lin, p, starts.topRows(4), 5);
  for (int k = 0; k < 4; ++k) CHECK(alone.errors[k] == a.errors[k]);
}

TEST_CASE("sensor: the zone loop gives evaluate_from's results under noise, delay and lag", "[sensor][zone]") {
  use_threads(1);
  const PendulumModel model(ModelOptions{});
  const LqrDesign lqr = design_lqr(model);
  LinearController c0(lqr.K, model.task().force_max), c1(lqr.K, model.task().force_max);
  ZoneSpec spec;
  spec.axis[0] = {"phi1", state_index(model, "phi1"), -0.9, 0.9, 3};
  spec.axis[1] = {"phi1dot", state_index(model, "phi1dot"), -3.0, 3.0, 3};
  spec.tests_per_cell = 6;
  spec.seed = 7;
  spec.protocol = EvalProtocol::of(model);
  spec.protocol.n_eval = 1500;
  spec.protocol.sensor.noise = {5e-2};  // enough for the noise to decide tests
  spec.protocol.sensor.delay = 1;
  spec.protocol.sensor.lag = 0.05;
  spec.batch = 5;  // refilled and compacted many times
  const ZoneResult r = run_zone(model, spec, {&c0, &c1});
  ZoneSpec quiet = spec;
  quiet.protocol.sensor = SensorActuator{};
  const ZoneResult r0 = run_zone(model, quiet, {&c0, &c1});
  int total = 0, fails = 0, other_noise_differs = 0;
  for (int iy = 0; iy < 3; ++iy)
    for (int ix = 0; ix < 3; ++ix) {
      LinearController direct(lqr.K, model.task().force_max);
      const Eigen::MatrixXd states = zone_cell_states(model, spec, ix, iy);
      const EvalResult e = evaluate_from(model, direct, spec.protocol, states, zone_cell_noise_seed(spec, ix, iy));
      CHECK(r.passed[iy * 3 + ix] == e.passed);
      total += e.passed;
      fails += e.passed < e.tests;
      // Another noise gives other counts somewhere: the comparison sees the noise streams.
      const EvalResult o = evaluate_from(model, direct, spec.protocol, states, zone_cell_noise_seed(spec, ix, iy) + 1);
      other_noise_differs += o.passed != e.passed;
    }
  CHECK(total > 0);
  CHECK(fails > 0);
  CHECK(other_noise_differs > 0);
  CHECK(r.passed != r0.passed);  // the sensors and actuator change the zone
}

TEST_CASE("sensor: the shipped LQR fails more tests with a 3-period delay than with none", "[sensor][lqr]") {
  use_threads(1);
  LoadedPolicy loaded = load_policy(std::string(NLINKRL_SOURCE_DIR) + "/models/lqr_2link.pt");
  const PendulumModel model = model_from_meta(loaded.meta);
  PolicyController pc = make_policy_controller(loaded, ForwardPath::kFast);
  EvalProtocol p = EvalProtocol::of(model);
  const EvalResult d0 = evaluate(model, *pc.controller, p, 12345);
  p.sensor.delay = 3;
  const EvalResult d3 = evaluate(model, *pc.controller, p, 12345);
  INFO("delay 0: " << d0.passed << "/" << d0.tests << ", delay 3: " << d3.passed << "/" << d3.tests);
  CHECK(d3.tests - d3.passed > d0.tests - d0.passed);
}

TEST_CASE("sensor: bad values are one UserError line", "[sensor]") {
  auto bad = [](const SensorActuator& sa) {
    try {
      sa.validate(6);
    } catch (const UserError& e) {
      return std::string(e.what()).find('\n') == std::string::npos;
    }
    return false;
  };
  SensorActuator sa;
  CHECK_NOTHROW(sa.validate(6));
  sa.noise = {-1e-3};
  CHECK(bad(sa));
  sa.noise = {1e-3, 1e-3};  // neither one nor 6
  CHECK(bad(sa));
  sa.noise = {NAN};
  CHECK(bad(sa));
  sa = {};
  sa.delay = 4;
  CHECK(bad(sa));
  sa.delay = -1;
  CHECK(bad(sa));
  sa = {};
  sa.lag = -0.1;
  CHECK(bad(sa));
  sa.lag = INFINITY;
  CHECK(bad(sa));
  sa = {};
  sa.quantum = -1;
  CHECK(bad(sa));
}

TEST_CASE("sensor flags: eval, zone and animate reject bad values in one line, exit 2", "[sensor][cli]") {
  const std::string dir = test::fresh_dir("sensor", "flags", true);
  const std::string policy = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_2link.pt";
  const std::vector<std::string> commands = {
      fmt::format("eval {} --tests 2 --n-eval 10", policy),
      fmt::format("zone {} --grid 2x2 --tests-per-cell 1 --n-eval 10 --no-plot --out {}/z", policy, dir),
      fmt::format("animate {} --seconds 0.2 --out {}/a.gif", policy, dir)};
  for (const auto& cmd : commands)
    for (const char* flags : {"--obs-noise -0.001", "--obs-noise nan", "--obs-noise 1e-3,1e-3", "--obs-noise x",
                              "--obs-quantum -1", "--obs-quantum inf", "--delay 4", "--delay -1", "--delay 1.5",
                              "--actuator-lag -0.02", "--actuator-lag nan"}) {
      const std::string args = cmd + " " + flags;
      INFO(args);
      const auto r = test::run_cli(args);
      INFO(r.out);
      CHECK(r.code == 2);
      CHECK(test::count_lines(r.out) == 1);
    }
  const auto noforce = test::run_cli(fmt::format("animate --force 1 --obs-noise 0.01 --seconds 0.2 --out {}/b.gif", dir));
  CHECK(noforce.code == 2);
  CHECK(test::count_lines(noforce.out) == 1);
  const auto help = test::run_cli("zone --help");
  CHECK(help.out.find("--actuator-lag") != std::string::npos);
}

TEST_CASE("sensor flags: eval records them and equals the library's evaluation", "[sensor][cli]") {
  use_threads(1);
  const std::string policy = std::string(NLINKRL_SOURCE_DIR) + "/models/lqr_2link.pt";
  const auto r = test::run_cli(
      fmt::format("eval {} --tests 20 --seed 9 --delay 3 --obs-noise 1e-3 --actuator-lag 0.03 --json", policy), false);
  INFO(r.out);
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["sensor_actuator"]["delay"] == 3);
  CHECK(j["sensor_actuator"]["obs_noise"] == nlohmann::json::array({1e-3}));
  CHECK(j["sensor_actuator"]["actuator_lag"] == 0.03);
  CHECK(j["sensor_actuator"]["obs_quantum"] == 0.0);
  LoadedPolicy loaded = load_policy(policy);
  const PendulumModel model = model_from_meta(loaded.meta);
  PolicyController pc = make_policy_controller(loaded, ForwardPath::kFast);
  EvalProtocol p = EvalProtocol::of(model);
  p.n_test = 20;
  p.sensor.delay = 3;
  p.sensor.noise = {1e-3};
  p.sensor.lag = 0.03;
  const EvalResult e = evaluate(model, *pc.controller, p, 9);
  CHECK(j["passed"] == e.passed);
  for (int k = 0; k < e.tests; ++k)
    if (std::isfinite(e.errors[k])) CHECK(j["errors"][k].get<double>() == e.errors[k]);
  // Without the flags, the record says off.
  const auto off = test::run_cli(fmt::format("eval {} --tests 2 --n-eval 10 --json", policy), false);
  REQUIRE(off.code == 0);
  const auto jo = nlohmann::json::parse(off.out);
  CHECK(jo["sensor_actuator"]["delay"] == 0);
  CHECK(jo["sensor_actuator"]["obs_noise"].empty());
}

TEST_CASE("sensor flags: animate's run is eval's test 1 under the same sensors and actuator", "[sensor][cli][animate]") {
  const std::string dir = test::fresh_dir("sensor", "animate", true);
  const std::string policy = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_2link.pt";
  const std::string flags = "--delay 1 --obs-noise 5e-3 --obs-quantum 1e-3 --actuator-lag 0.04";
  auto rows_of = [](const std::string& text) {
    std::vector<std::vector<double>> rows;
    std::istringstream in(text);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::vector<double> row;
      std::istringstream cells(line);
      for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
      rows.push_back(row);
    }
    return rows;
  };
  const auto an = test::run_cli(fmt::format("animate {} --seed 31 --seconds 2 --fps 5 --out {}/a.gif --trajectory {}/a.csv {}",
                                            policy, dir, dir, flags));
  INFO(an.out);
  REQUIRE(an.code == 0);
  const auto ev = test::run_cli(fmt::format("eval {} --tests 1 --n-eval 100 --seed 31 --trace {}/t.csv --trace-test 1 {}",
                                            policy, dir, flags));
  INFO(ev.out);
  REQUIRE(ev.code == 0);
  const auto a = rows_of(test::read_text(dir + "/a.csv"));
  const auto t = rows_of(test::read_text(dir + "/t.csv"));
  REQUIRE(a.size() == 101);
  REQUIRE(t.size() == 101);
  REQUIRE(t[0].size() == 9);  // t, 6 states, force (applied), command
  for (size_t k = 0; k < a.size(); ++k)
    for (size_t i = 1; i <= 7; ++i) REQUIRE(t[k][i] == Approx(a[k][i]).epsilon(1e-8).margin(1e-12));
  // The applied force is 0 N in the first period (the delay) and follows the command after.
  CHECK(a[0][7] == 0.0);
  CHECK(t[0][8] != 0.0);
  // Without the flags the run is another one.
  const auto plain = test::run_cli(fmt::format("animate {} --seed 31 --seconds 2 --fps 5 --out {}/b.gif --trajectory {}/b.csv",
                                               policy, dir, dir));
  REQUIRE(plain.code == 0);
  const auto b = rows_of(test::read_text(dir + "/b.csv"));
  REQUIRE(b.size() == a.size());
  CHECK(b[50][7] != a[50][7]);
}
