// Physics of the environment checked against independent facts: conservation of energy,
// the closed-form eigenvalue of the linearised 1-link system, geometry, a finer integration.
#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "nlinkrl/env/chain_dynamics.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/util/fixed_dense.hpp"
#include "batch_rows.hpp"
#include "nlinkrl/util/eigenvalues.hpp"

using namespace nlinkrl;

namespace {

ModelOptions options(int links, int substeps) {
  ModelOptions o;
  o.links = links;
  o.substeps = substeps;
  return o;
}

using test::set_state_row;
using test::state_row;

}  // namespace

TEST_CASE("energy is conserved without force, friction or springs", "[env][physics]") {
  for (int links : {1, 2, 3}) {
    PendulumModel model(options(links, 100));  // fine substeps: h = 2e-4 s
    PendulumBatch batch(model, 1);
    std::vector<double> s(model.state_dim(), 0.0);
    s[1] = 0.3;                      // a large swing that exercises every term
    if (links > 1) s[2] = -0.2;
    s[links + 1] = 0.1;              // cart moving
    set_state_row(batch, s, 0);
    const double e0 = model.energy(state_row(batch, 0).data());
    const double zero = 0;
    double worst = 0;
    for (int step = 0; step < 500; ++step) {  // 10 s
      batch.integrate(&zero);
      const double e = model.energy(state_row(batch, 0).data());
      worst = std::max(worst, std::abs(e - e0) / std::abs(e0));
    }
    INFO("links = " << links << ", worst relative drift = " << worst);
    CHECK(worst < 1e-6);
    // The swing really happened (the test would be empty if nothing moved).
    CHECK(std::abs(batch.states()(0, 1) - 0.3) > 0.1);
  }
}

TEST_CASE("1-link upright linearisation has the closed-form unstable eigenvalue", "[env][physics]") {
  PendulumModel model(options(1, 1));
  ChainDynamics dyn(model, 1);
  const int d = model.state_dim();
  Eigen::MatrixXd J(d, d);
  const double eps = 1e-6, zero = 0;
  for (int i = 0; i < d; ++i) {
    std::vector<double> sp(d, 0.0), sm(d, 0.0), fp(d), fm(d);
    sp[i] = eps;
    sm[i] = -eps;
    dyn.derivative(sp.data(), &zero, nullptr, fp.data());
    dyn.derivative(sm.data(), &zero, nullptr, fm.data());
    for (int r = 0; r < d; ++r) J(r, i) = (fp[r] - fm[r]) / (2 * eps);
  }
  const double lambda = eigenvalues(J).real().maxCoeff();
  // sqrt(m g l_c / (I_joint - m^2 l_c^2 / (M + m))) with M = 1, m = 0.1, l_c = 0.5, I = 0.05.
  const double m = 0.1, g = 9.81, lc = 0.5, I = 0.05, M = 1.0;
  const double expected = std::sqrt(m * g * lc / (I - m * m * lc * lc / (M + m)));
  CHECK(expected == Approx(3.2058).epsilon(1e-4));
  CHECK(lambda == Approx(expected).epsilon(1e-7));
}

TEST_CASE("sign convention: phi1 > 0 puts the tip at negative x and falls further", "[env][physics]") {
  PendulumModel model(options(1, 2));
  PendulumBatch batch(model, 1);
  set_state_row(batch, {0, 0.1, 0, 0}, 0);
  CHECK(model.tip_x(state_row(batch, 0).data()) == Approx(-std::sin(0.1)));
  const double zero = 0;
  for (int i = 0; i < 10; ++i) batch.integrate(&zero);
  CHECK(batch.states()(0, 1) > 0.1);  // gravity tips it further counter-clockwise
  CHECK(batch.states()(0, 3) > 0);
  CHECK(batch.states()(0, 0) > 0);    // the cart recoils towards +x
}

TEST_CASE("angles are relative: 2-link tip position", "[env][physics]") {
  PendulumModel model(options(2, 1));
  // x = 0.3, phi1 = 0.2, phi2 = -0.5: absolute angles 0.2 and -0.3.
  const double s[6] = {0.3, 0.2, -0.5, 0, 0, 0};
  CHECK(model.tip_x(s) == Approx(0.3968508758662783).epsilon(1e-12));
  // Potential energy: link 1 COM at 0.5 cos 0.2, link 2 COM at cos 0.2 + 0.5 cos(-0.3).
  CHECK(model.potential_energy(s) ==
        Approx(0.1 * 9.81 * (0.5 * std::cos(0.2) + std::cos(0.2) + 0.5 * std::cos(0.3))));
}

TEST_CASE("default substeps agree with a 40x finer integration", "[env][physics]") {
  for (int links : {1, 2, 3}) {
    const int default_substeps = PendulumModel::default_substeps(links);
    PendulumModel coarse(options(links, default_substeps));
    PendulumModel fine(options(links, 40 * default_substeps));
    PendulumBatch a(coarse, 4, 11), b(fine, 4, 11);
    a.reset_all();
    b.reset_all();  // same seed: the same initial states
    REQUIRE(a.states() == b.states());
    const double f_max = coarse.task().force_max;
    std::vector<double> f(4);
    double worst = 0;
    for (int step = 0; step < 100; ++step) {  // 2 s under a varying force
      for (int k = 0; k < 4; ++k) f[k] = 0.3 * f_max * std::sin(0.1 * step + k);
      a.integrate(f.data());
      b.integrate(f.data());
      worst = std::max(worst, (a.states() - b.states()).cwiseAbs().maxCoeff());
    }
    INFO("links = " << links << ", substeps = " << default_substeps << ", max deviation = " << worst);
    CHECK(worst < 1e-4);
  }
}

TEST_CASE("a batch of K copies equals K single runs bit for bit", "[env]") {
  for (int links : {1, 2, 3, 5}) {
    PendulumModel model(options(links, 2));
    const int K = 7;
    PendulumBatch batch(model, K, 3);
    batch.reset_all();
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-model.task().force_max, model.task().force_max);
    std::vector<std::vector<double>> forces(50, std::vector<double>(K));
    for (auto& f : forces)
      for (auto& v : f) v = u(rng);
    std::vector<PendulumBatch> singles;
    for (int k = 0; k < K; ++k) {
      singles.emplace_back(model, 1);
      set_state_row(singles.back(), state_row(batch, k), 0);
    }
    for (const auto& f : forces) {
      batch.step(f.data());
      for (int k = 0; k < K; ++k) singles[k].step(&f[k]);
    }
    for (int k = 0; k < K; ++k) {
      CHECK(state_row(batch, k) == state_row(singles[k], 0));
      CHECK(batch.rewards()[k] == singles[k].rewards()[0]);
    }
  }
}

TEST_CASE("the dynamics give the same bits at every vector width", "[env][physics]") {
  // Two, four and eight copies per register (SSE2, AVX2, AVX-512F): element-wise IEEE
  // arithmetic, so every width must give the scalar expression's bits. 13 copies: whole blocks
  // and a partial one at every width; angles beyond the fast sin/cos range take libm.
  std::vector<fixed::Kernels> widths;
  for (fixed::Kernels k : {fixed::Kernels::kSse2, fixed::Kernels::kAvx2, fixed::Kernels::kAvx512}) {
    if (fixed::kernels_available(k)) widths.push_back(k);
    else WARN("this CPU has no " << fixed::kernels_name(k) << ": that width is not compared here");
  }
  const fixed::Kernels before = fixed::kernels();
  const int K = 13;
  for (int links : {1, 2, 3, 4, 5}) {
    for (bool torques : {false, true}) {
      ModelOptions o = options(links, 1);
      if (torques) o.friction = 0.05;
      const PendulumModel model(o);
      const int d = model.state_dim();
      std::mt19937_64 rng(100 + links);
      std::uniform_real_distribution<double> u(-2.0, 2.0);
      std::vector<double> state(static_cast<size_t>(K) * d), force(K), k_sd(links + 1), d_sd(links + 1);
      for (double& v : state) v = u(rng);
      for (double& v : force) v = 20 * u(rng);
      for (int j = 0; j <= links; ++j) k_sd[j] = 10 + 5 * j, d_sd[j] = 0.5 + j;
      state[static_cast<size_t>(1) * K + 4] = 1e6;  // copy 4's first angle: libm's sin and cos
      const SpringDamperView springs{k_sd.data(), d_sd.data()};
      std::vector<std::vector<double>> derivs;
      std::vector<int> lanes;
      for (fixed::Kernels k : widths) {
        fixed::use_kernels(k);
        ChainDynamics dynamics(model, K);
        std::vector<double> deriv(state.size(), -1.0);
        dynamics.derivative(state.data(), force.data(), torques ? &springs : nullptr, deriv.data());
        derivs.push_back(deriv);
        lanes.push_back(dynamics.lanes());
      }
      fixed::use_kernels(before);
      INFO("links " << links << (torques ? ", springs and friction" : ""));
      for (size_t w = 1; w < derivs.size(); ++w) {
        CHECK(lanes[w] > lanes[w - 1]);  // guard: each width really runs at its own lane count
        CHECK(derivs[w] == derivs[0]);
      }
      // guard: a real derivative (accelerations written, none left at the fill value)
      CHECK(std::count(derivs[0].begin(), derivs[0].end(), -1.0) == 0);
      CHECK(derivs[0][static_cast<size_t>(links + 1) * K] != 0.0);
    }
  }
}
