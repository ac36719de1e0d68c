// The environment variants of issue 14: the linear friction law, episodes without a time
// limit, and the generalized-alpha integrator, each against hand-worked values or an
// independent reference (a fine RK4 integration, the energy of the free motion).
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/env/generalized_alpha.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/lqr.hpp"
#include "linear_controller.hpp"
#include "nlinkrl/util/error.hpp"
#include "batch_rows.hpp"
#include "nlinkrl/util/eigenvalues.hpp"

using namespace nlinkrl;

namespace {

constexpr double kPi = 3.14159265358979323846;

using test::set_state_row;
using test::state_row;

ModelOptions generalized_alpha(int links, double rho_inf, double dt = 0.02, int substeps = 0) {
  ModelOptions o;
  o.links = links;
  o.integrator = "generalized-alpha";
  o.rho_inf = rho_inf;
  o.dt = dt;
  o.substeps = substeps;
  return o;
}

// The state after `seconds` of free motion (no force) from s0.
std::vector<double> free_motion(const ModelOptions& o, const std::vector<double>& s0, double seconds) {
  const PendulumModel model(o);
  PendulumBatch batch(model, 1);
  set_state_row(batch, s0);
  const double zero = 0;
  const long steps = std::lround(seconds / o.dt);
  for (long i = 0; i < steps; ++i) batch.integrate(&zero);
  return state_row(batch);
}

double max_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// --- Friction law -------------------------------------------------------------------------

// 1 link at phi = 0: the mass matrix is [[M, -a], [-a, b]] with M = 1.1, a = m l_c = 0.05,
// b = I = 0.05, so a joint torque tau changes phi'' by tau M / (M b - a^2) = tau * 1.1 / 0.0525
// whatever the velocity terms (they cancel in the difference with the frictionless model).
TEST_CASE("linear friction law: F w/eps inside the zone, F sign(w) beyond (hand-worked)", "[env][friction]") {
  const double F = 0.02 * 0.1 * 9.81 * 1.0;  // f_rel m g L
  const double gain = 1.1 / 0.0525;         // d phi'' / d tau at phi = 0
  ModelOptions o;
  o.friction = 0.02;
  o.friction_eps = 0.01;
  auto torque = [&](const std::string& law, double w) {
    ModelOptions f = o;
    f.friction_law = law;
    ModelOptions none = o;
    none.friction = 0;
    const PendulumModel with(f), without(none);
    ChainDynamics a(with, 1), b(without, 1);
    const double s[4] = {0, 0, 0, w}, force = 0;
    double da[4], db[4];
    a.derivative(s, &force, nullptr, da);
    b.derivative(s, &force, nullptr, db);
    return (da[3] - db[3]) / gain;
  };
  // Inside |w| <= eps: proportional, F w / eps (opposing w).
  CHECK(torque("linear", 0.004) == Approx(-F * 0.4).epsilon(1e-12));
  CHECK(torque("linear", -0.0025) == Approx(F * 0.25).epsilon(1e-12));
  CHECK(torque("linear", 0.01) == Approx(-F).epsilon(1e-12));  // the edge of the zone
  CHECK(torque("linear", 0.0) == 0.0);
  // Beyond: the full Coulomb torque F sign(w), for any speed.
  CHECK(torque("linear", 0.0100001) == Approx(-F).epsilon(1e-12));
  CHECK(torque("linear", 0.5) == Approx(-F).epsilon(1e-12));
  CHECK(torque("linear", -3.0) == Approx(F).epsilon(1e-12));
  // The default law for comparison: F tanh(w / eps), below F at w = eps.
  CHECK(torque("tanh", 0.004) == Approx(-F * std::tanh(0.4)).epsilon(1e-12));
  CHECK(torque("tanh", 0.01) == Approx(-F * std::tanh(1.0)).epsilon(1e-12));
}

TEST_CASE("with friction the energy decreases under both laws", "[env][friction]") {
  for (const char* law : {"tanh", "linear"}) {
    for (const char* integrator : {"rk4", "generalized-alpha"}) {
      INFO(law << ", " << integrator);
      ModelOptions o;
      o.links = 2;
      o.friction = 0.02;
      o.friction_law = law;
      o.integrator = integrator;
      o.rho_inf = 1.0;  // no numerical damping: what is lost is friction's
      ModelOptions none = o;
      none.friction = 0;
      const PendulumModel with(o), without(none);
      PendulumBatch a(with, 1), b(without, 1);
      // Hanging links swinging: a free motion that stays bounded for the 5 s.
      for (auto* batch : {&a, &b}) set_state_row(*batch, {0, kPi + 0.3, -0.4, 0, 1.0, 0});
      const double zero = 0;
      const double e0 = with.energy(state_row(a).data());
      double previous = e0;
      for (int i = 0; i < 250; ++i) {
        a.integrate(&zero);
        b.integrate(&zero);
        const double e = with.energy(state_row(a).data());
        REQUIRE(e <= previous + 1e-7);  // up to the integrator's own energy error
        previous = e;
      }
      CHECK(with.energy(state_row(a).data()) < without.energy(state_row(b).data()) - 1e-3);
    }
  }
}

TEST_CASE("friction law, integrator and rho_inf are validated with one-line errors", "[env][validation]") {
  ModelOptions o;
  o.friction_law = "cubic";
  CHECK(error_of([&] { PendulumModel m(o); }) == "friction law must be tanh or linear, got 'cubic'");
  o = ModelOptions{};
  o.integrator = "euler";
  CHECK(error_of([&] { PendulumModel m(o); }) == "integrator must be rk4 or generalized-alpha, got 'euler'");
  for (double rho : {-0.1, 1.5, std::nan("")}) {
    o = ModelOptions{};
    o.rho_inf = rho;
    CHECK_THAT(error_of([&] { PendulumModel m(o); }), Catch::StartsWith("rho_inf must be in [0, 1], got"));
  }
  o = ModelOptions{};
  o.friction_eps = 0;
  CHECK_THAT(error_of([&] { PendulumModel m(o); }), Catch::StartsWith("friction smoothing eps must be > 0"));
  // The same from a configuration file.
  CHECK(error_of([] { TrainConfig::from_toml_string("[model]\nfriction_law = \"cubic\"\n", "c.toml"); }) ==
        "friction law must be tanh or linear, got 'cubic'");
  const TrainConfig c = TrainConfig::from_toml_string(
      "[model]\nfriction_law = \"linear\"\nintegrator = \"generalized-alpha\"\nrho_inf = 0.8\n"
      "[task]\ntime_limit = false\n", "c.toml");
  CHECK(c.model.friction_law == "linear");
  CHECK(c.model.integrator == "generalized-alpha");
  CHECK(c.model.rho_inf == 0.8);
  CHECK_FALSE(c.task.time_limit);
  CHECK(TrainConfig::from_toml_string(c.to_toml(), "resolved.toml").to_toml() == c.to_toml());
}

TEST_CASE("the defaults are today's model: tanh friction, RK4, a time limit", "[env]") {
  const ModelOptions o;
  const PendulumModel model(o);
  CHECK(model.friction_law() == FrictionLaw::kTanh);
  CHECK(model.integrator() == Integrator::kRk4);
  CHECK(model.task().time_limit);
  CHECK(model.substeps() == 1);
  CHECK(PendulumModel(generalized_alpha(3, 0.9)).substeps() == 1);  // one step per 0.02 s
  CHECK(PendulumModel(generalized_alpha(3, 0.9, 0.02, 4)).substeps() == 4);
}

// --- Time limit ---------------------------------------------------------------------------

TEST_CASE("without a time limit a balanced copy is never truncated", "[env][task]") {
  ModelOptions o;
  o.links = 2;
  const LqrDesign lqr = design_lqr(PendulumModel(o));
  for (bool limit : {true, false}) {
    INFO("time_limit = " << limit);
    TaskParams task = PendulumModel::default_task(2);
    task.max_episode_steps = 200;
    task.time_limit = limit;
    const PendulumModel model(o, task);
    LinearController controller(lqr.K, task.force_max);
    PendulumBatch batch(model, 3, 5);
    batch.reset_all();
    set_state_row(batch, std::vector<double>(model.state_dim(), 0.0), 0);  // at rest upright, exactly
    Eigen::VectorXd f;
    int truncations = 0, longest = 0;
    for (int t = 0; t < 3 * task.max_episode_steps + 7; ++t) {
      controller.forces(batch.states(), f);
      batch.step(f.data());
      for (int k = 0; k < 3; ++k) {
        REQUIRE_FALSE(batch.terminated()[k]);  // balanced: only a time limit could end it
        truncations += batch.truncated()[k];
        longest = std::max(longest, batch.episode_steps()[k]);
        if (batch.truncated()[k]) CHECK(batch.episode_steps()[k] == task.max_episode_steps);
      }
      batch.reset_done();
    }
    if (limit) {
      CHECK(truncations == 3 * 3);
      CHECK(longest == task.max_episode_steps);
    } else {
      CHECK(truncations == 0);
      CHECK(longest == 3 * task.max_episode_steps + 7);
    }
  }
}

// --- Generalized-alpha --------------------------------------------------------------------

TEST_CASE("generalized-alpha parameters from rho_inf (hand-worked)", "[env][integrator]") {
  const auto p = GeneralizedAlphaParams::from_rho_inf(0.9);
  CHECK(p.alpha_m == Approx(8.0 / 19).epsilon(1e-15));
  CHECK(p.alpha_f == Approx(9.0 / 19).epsilon(1e-15));
  CHECK(p.gamma == Approx(21.0 / 38).epsilon(1e-15));
  CHECK(p.beta == Approx(100.0 / 361).epsilon(1e-15));
  const auto t = GeneralizedAlphaParams::from_rho_inf(1.0);  // the trapezoidal rule
  CHECK(t.alpha_m == 0.5);
  CHECK(t.alpha_f == 0.5);
  CHECK(t.gamma == 0.5);
  CHECK(t.beta == 0.25);
  const auto z = GeneralizedAlphaParams::from_rho_inf(0.0);  // asymptotic annihilation
  CHECK(z.alpha_m == -1.0);
  CHECK(z.alpha_f == 0.0);
  CHECK(z.gamma == 1.5);
  CHECK(z.beta == 1.0);
}

// A free swing about the hanging position (phi1 = pi + 0.4), 1 s, against RK4 with 1e-4 s steps.
// Within one RL step the scheme proper has order 2; at rho_inf = 1 it is the trapezoidal
// rule, and its restart at every step costs nothing, so halving the step quarters the error.
TEST_CASE("generalized-alpha is second order against a fine RK4 reference", "[env][integrator]") {
  for (int links : {1, 2}) {
    INFO("links = " << links);
    std::vector<double> s0(2 * links + 2, 0.0);
    s0[1] = kPi + 0.4;
    if (links > 1) s0[2] = -0.3;
    s0[links + 1] = 0.2;
    ModelOptions ref;
    ref.links = links;
    ref.dt = 1e-4;
    ref.substeps = 1;
    const auto exact = free_motion(ref, s0, 1.0);
    auto order_of = [&](const std::vector<double>& errors) {
      std::vector<double> orders;
      for (size_t i = 0; i + 1 < errors.size(); ++i) orders.push_back(std::log2(errors[i] / errors[i + 1]));
      return orders;
    };
    // rho_inf = 0.9, the RL step of 0.02 s split into 4, 8, 16, 32 substeps.
    std::vector<double> errors_substeps;
    for (int s : {4, 8, 16, 32})
      errors_substeps.push_back(max_difference(free_motion(generalized_alpha(links, 0.9, 0.02, s), s0, 1.0), exact));
    for (double p : order_of(errors_substeps)) {
      INFO("rho_inf 0.9 substeps: errors " << errors_substeps[0] << " .. " << errors_substeps.back() << ", order " << p);
      CHECK(p == Approx(2.0).margin(0.15));
    }
    // rho_inf = 1, one step per (test-only) dt of 0.01, 0.005, 0.0025 s.
    std::vector<double> errors;
    for (double dt : {0.01, 0.005, 0.0025}) errors.push_back(max_difference(free_motion(generalized_alpha(links, 1.0, dt), s0, 1.0), exact));
    for (double p : order_of(errors)) {
      INFO("rho_inf 1 dt: errors " << errors[0] << " .. " << errors.back() << ", order " << p);
      CHECK(p == Approx(2.0).margin(0.15));
    }
    // rho_inf = 0.9 restarted at every step (one step per dt): the restart's velocity error
    // (gamma (1 - alpha_f) / (1 - alpha_m) - 1/2) h^2 q''' per step adds up to first order:
    // the observed order falls below 2 and at h = 0.00125 s the error exceeds that of the same h
    // restarted every 0.02 s only (measured: 1.14 times for 1 link, 10 times for 2 links).
    const double every_16 = errors_substeps[2];  // 16 substeps of 0.00125 s per 0.02 s
    errors.clear();
    for (double dt : {0.005, 0.0025, 0.00125}) errors.push_back(max_difference(free_motion(generalized_alpha(links, 0.9, dt), s0, 1.0), exact));
    const auto restarted = order_of(errors);
    WARN(links << " links, rho_inf 0.9, one step per dt 0.005 .. 0.00125 s: errors " << errors[0] << ", "
               << errors[1] << ", " << errors[2] << " (observed orders " << restarted[0] << ", " << restarted[1]
               << "); restarted every 0.02 s only: " << every_16);
    CHECK(restarted[1] < 1.9);
    CHECK(errors[2] > every_16);
  }
}

double oscillation_energy(const PendulumModel& model, const std::vector<double>& s) {
  std::vector<double> rest(s.size(), 0.0);
  rest[1] = kPi;  // hanging at rest: the minimum of the energy
  return model.energy(s.data()) - model.energy(rest.data());
}

// The free oscillation about the hanging position, 10 s at the RL step of 0.02 s. rho_inf = 1
// (no numerical damping) keeps the energy; smaller rho_inf removes more of it, monotonically.
TEST_CASE("generalized-alpha: energy kept at rho_inf = 1, numerical damping monotone in rho_inf", "[env][integrator]") {
  const std::vector<double> s0 = {0, kPi + 0.3, 0, 0};
  const PendulumModel plain{ModelOptions{}};
  const double e0 = oscillation_energy(plain, s0);
  double previous = e0 * (1 + 1e-9);
  for (double rho : {1.0, 0.95, 0.9, 0.8, 0.5}) {
    const double e = oscillation_energy(plain, free_motion(generalized_alpha(1, rho), s0, 10.0));
    WARN("rho_inf = " << rho << ": oscillation energy after 10 s = " << e / e0 << " of the initial");
    if (rho == 1.0) CHECK(std::abs(e - e0) < 1e-4 * e0);
    else CHECK(e < previous);
    previous = e;
  }
  // The damping is the restart's: the uninterrupted scheme (500 substeps of 0.02 s in one
  // step of 10 s) at rho_inf = 0.9 keeps the low frequency's energy to 1e-5.
  const double uninterrupted = oscillation_energy(plain, free_motion(generalized_alpha(1, 0.9, 10.0, 500), s0, 10.0));
  const double restarted = oscillation_energy(plain, free_motion(generalized_alpha(1, 0.9), s0, 10.0));
  WARN("rho_inf = 0.9 uninterrupted: " << uninterrupted / e0 << ", restarted every 0.02 s: " << restarted / e0);
  CHECK(std::abs(uninterrupted - e0) < 1e-5 * e0);
  CHECK(e0 - restarted > 1e-3 * e0);
}

// A short swing: the upright chain falling freely from small angles for T = 1.5 / lambda
// (lambda the fastest unstable eigenvalue of the linearisation), so the motion grows about
// e^1.5 = 4.5 times and stays near the linear regime; 0.02 s steps against RK4 on 1e-4 s
// steps. Tolerance, relative to the largest state component: on the mode x'' = lambda^2 x the
// trapezoidal part errs by (h lambda)^3 / 12 per step, T h^2 lambda^3 / 12 = h^2 lambda^2 / 8
// in all, and the restart's velocity error 0.0024 h^2 q''' per step adds 0.0024 h lambda^2 T
// lambda = 0.0036 h lambda^2; the bound is twice their sum (the measured values are printed).
TEST_CASE("generalized-alpha at 0.02 s stays close to a fine RK4 trajectory", "[env][integrator]") {
  const double h = 0.02, delta = 0.0024;
  for (int links : {1, 2, 3}) {
    ModelOptions fine_o;
    fine_o.links = links;
    fine_o.dt = 1e-4;
    fine_o.substeps = 1;
    Eigen::MatrixXd A, B;
    linearise_upright(PendulumModel(fine_o), A, B);
    const double lambda = eigenvalues(A).real().maxCoeff();
    const double T = std::round(1.5 / lambda / h) * h;
    std::vector<double> s0(2 * links + 2, 0.0);
    const double angles[] = {0.02, -0.01, 0.01};
    for (int j = 0; j < links; ++j) s0[1 + j] = angles[j];
    const auto ga = free_motion(generalized_alpha(links, 0.9), s0, T);
    const auto fine = free_motion(fine_o, s0, T);
    double size = 0;
    for (double v : fine) size = std::max(size, std::abs(v));
    const double relative = max_difference(ga, fine) / size;
    const double bound = 2 * (h * h * lambda * lambda / 8 + delta * h * lambda * lambda * 1.5);
    WARN(links << " links: lambda = " << lambda << " 1/s, T = " << T << " s, largest state " << size
               << ", deviation / largest = " << relative << " (bound " << bound << ")");
    CHECK(relative < bound);
  }
}
TEST_CASE("generalized-alpha: a batch of K copies equals K single runs bit for bit", "[env][integrator]") {
  for (int links : {1, 3}) {
    ModelOptions o = generalized_alpha(links, 0.9);
    o.friction = 0.02;
    o.friction_law = "linear";  // kinks in the residual: copies need different iterations
    const PendulumModel model(o);
    const int K = 5;
    PendulumBatch batch(model, K, 3);
    batch.reset_all();
    std::vector<PendulumBatch> singles;
    for (int k = 0; k < K; ++k) {
      singles.emplace_back(model, 1);
      set_state_row(singles.back(), state_row(batch, k));
    }
    std::vector<double> f(K);
    for (int step = 0; step < 40; ++step) {
      for (int k = 0; k < K; ++k) f[k] = (k % 2 ? 1 : -1) * 0.2 * model.task().force_max * std::cos(0.3 * step);
      batch.integrate(f.data());
      for (int k = 0; k < K; ++k) singles[k].integrate(&f[k]);
    }
    for (int k = 0; k < K; ++k) CHECK(state_row(batch, k) == state_row(singles[k]));
  }
}
