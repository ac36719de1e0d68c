// Springs, friction, reward, termination and validation of the environment.
#include <cmath>

#include <catch2/catch.hpp>

#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/util/error.hpp"

using namespace nlinkrl;

namespace {
PendulumModel model_of(int links, double friction = 0) {
  ModelOptions o;
  o.links = links;
  o.friction = friction;
  return PendulumModel(o);
}
}  // namespace

TEST_CASE("joint springs alone hold a 1-link pendulum upright iff k > m g l_c", "[env][springs]") {
  const PendulumModel model = model_of(1);
  const double mglc = 0.1 * 9.81 * 0.5;
  auto final_angle = [&](double k) {
    PendulumBatch batch(model, 1);
    batch.set_spring_dampers({{0.0, k}, {0.0, 0.1 * k}});
    batch.states()(0, 1) = 0.05;
    const double zero = 0;
    double worst = 0;
    for (int i = 0; i < 1000; ++i) {  // 20 s without control
      batch.integrate(&zero);
      worst = std::max(worst, std::abs(batch.states()(0, 1)));
      if (worst > 1.0) break;
    }
    return worst;
  };
  CHECK(final_angle(1.2 * mglc) < 0.06);  // held: never leaves the initial tilt
  CHECK(final_angle(0.8 * mglc) > 1.0);   // too weak: falls
}

TEST_CASE("friction only removes energy", "[env][friction]") {
  const PendulumModel with = model_of(2, 0.02), without = model_of(2, 0.0);
  PendulumBatch a(with, 1), b(without, 1);
  for (auto* batch : {&a, &b}) {
    batch->states()(0, 1) = 0.3;
    batch->states()(0, 2) = -0.4;
    batch->states()(0, 4) = 1.0;
  }
  auto energy = [](const PendulumModel& m, const PendulumBatch& batch) {
    std::vector<double> s(batch.state_dim());
    for (int i = 0; i < batch.state_dim(); ++i) s[i] = batch.states()(0, i);
    return m.energy(s.data());
  };
  const double zero = 0;
  double previous = energy(with, a);
  for (int i = 0; i < 250; ++i) {
    a.integrate(&zero);
    b.integrate(&zero);
    const double e = energy(with, a);
    REQUIRE(e <= previous + 1e-9);
    previous = e;
  }
  CHECK(energy(with, a) < energy(without, b) - 1e-3);
}

TEST_CASE("reward of Eq. 1 and termination on worked examples", "[env][task]") {
  SECTION("1 link: x = 0.1, phi1 = 0.05") {
    const PendulumModel model = model_of(1);
    PendulumBatch batch(model, 1);
    batch.states().row(0) << 0.1, 0.05, 0, 0;
    // tip x = 0.1 - sin 0.05 = 0.0500208307; r = 1 - 0.5*0.05002/1.2 - 0.5*0.05/(pi/20).
    CHECK(batch.reward_of(0) == Approx(0.8200030441042206).epsilon(1e-12));
    CHECK_FALSE(batch.out_of_bounds(0));
  }
  SECTION("2 links: x = 0.2, phi = (0.1, -0.05)") {
    const PendulumModel model = model_of(2);
    PendulumBatch batch(model, 1);
    batch.states().row(0) << 0.2, 0.1, -0.05, 0, 0, 0;
    CHECK(batch.reward_of(0) == Approx(0.8736633185029543).epsilon(1e-12));
  }
  SECTION("termination thresholds") {
    const PendulumModel model = model_of(1);
    PendulumBatch batch(model, 1);
    batch.states().row(0) << 1.21, 0, 0, 0;
    CHECK(batch.out_of_bounds(0));  // |x| > chi_x = 1.2
    batch.states().row(0) << 0, 0.158, 0, 0;
    CHECK(batch.out_of_bounds(0));  // |phi| > pi/20 = 0.15708
    batch.states().row(0) << 0, -0.157, 0, 0;
    CHECK_FALSE(batch.out_of_bounds(0));
    batch.states().row(0) << 0, NAN, 0, 0;
    CHECK(batch.out_of_bounds(0));
  }
  SECTION("truncation at the max episode length, not before") {
    const PendulumModel model = model_of(1);
    PendulumBatch batch(model, 1);
    const double zero = 0;
    for (int i = 0; i < 1279; ++i) {
      batch.states().setZero();  // held at the equilibrium: never terminates
      batch.step(&zero);
      REQUIRE_FALSE(batch.truncated()[0]);
    }
    batch.step(&zero);
    CHECK(batch.truncated()[0]);
    CHECK_FALSE(batch.terminated()[0]);
    CHECK(batch.rewards()[0] == 1.0);
    batch.reset_done();
    CHECK(batch.episode_steps()[0] == 0);
    CHECK(batch.states().cwiseAbs().maxCoeff() <= 0.05);
  }
}

TEST_CASE("resets are uniform in +-x_init and reproducible from the seed", "[env][task]") {
  const PendulumModel model = model_of(2);
  PendulumBatch a(model, 200, 42), b(model, 200, 42), c(model, 200, 43);
  a.reset_all();
  b.reset_all();
  c.reset_all();
  CHECK(a.states() == b.states());
  CHECK(a.states() != c.states());
  CHECK(a.states().cwiseAbs().maxCoeff() <= 0.05);
  CHECK(a.states().cwiseAbs().maxCoeff() > 0.045);
  CHECK(std::abs(a.states().mean()) < 0.005);
}

TEST_CASE("bad configurations are rejected with a message", "[env][validation]") {
  ModelOptions o;
  o.links = 0;
  CHECK_THROWS_WITH(PendulumModel(o), Catch::Contains("links"));
  o = ModelOptions{};
  o.link_mass = -1;
  CHECK_THROWS_WITH(PendulumModel(o), Catch::Contains("mass"));
  o = ModelOptions{};
  o.substeps = -1;
  CHECK_THROWS_WITH(PendulumModel(o), Catch::Contains("substeps"));
  o = ModelOptions{};
  o.friction = NAN;
  CHECK_THROWS_AS(PendulumModel(o), UserError);
  o = ModelOptions{};
  o.length_scale = 0;
  CHECK_THROWS_WITH(PendulumModel(o), Catch::Contains("length scale"));
  const PendulumModel model = model_of(2);
  PendulumBatch batch(model, 1);
  CHECK_THROWS_WITH(batch.set_spring_dampers({{1.0, 2.0}, {}}), Catch::Contains("3 values"));
  CHECK_THROWS_WITH(batch.set_spring_dampers({{1.0, -2.0, 0}, {}}), Catch::Contains(">= 0"));
  CHECK_THROWS_AS(PendulumBatch(model, 0), UserError);
}
