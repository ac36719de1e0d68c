// The curriculum's coefficients acting on the pendulum: static deflection of the cart spring,
// a joint spring holding the link, and the exact unassisted system after the last stage.
#include <cmath>

#include <catch2/catch.hpp>

#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"

using namespace nlinkrl;

namespace {
PendulumModel model_of(int links) {
  ModelOptions o;
  o.links = links;
  return PendulumModel(o);
}

bool bit_identical(const PendulumBatch& a, const PendulumBatch& b) {
  return (a.states().array() == b.states().array()).all() &&
         (a.rewards().array() == b.rewards().array()).all() && a.terminated() == b.terminated() &&
         a.truncated() == b.truncated();
}
}  // namespace

TEST_CASE("after the last stage stepping is bit-identical to no curriculum", "[curriculum]") {
  for (int links : {1, 2}) {
    INFO("links = " << links);
    const PendulumModel model = model_of(links);
    const long T = 50;
    const Curriculum cl(Schedule::from_values(links == 1 ? "1,8" : "1,16,4", T, links));
    PendulumBatch with(model, 3, 11), without(model, 3, 11), still_assisted(model, 3, 11);
    with.reset_all();
    without.reset_all();
    still_assisted.reset_all();
    REQUIRE(bit_identical(with, without));
    // `with` held springs before the end, so switching back to the unassisted path is tested.
    with.set_spring_dampers(cl.coefficients(0));
    still_assisted.set_spring_dampers(cl.coefficients(T - 1));
    SpringDampers sd;
    bool same = true;
    for (int i = 0; i < 100; ++i) {
      const long t = T + i;
      cl.coefficients(t, sd);
      REQUIRE(cl.finished(t));
      REQUIRE(sd.all_zero());
      with.set_spring_dampers(sd);
      double forces[3];
      for (int k = 0; k < 3; ++k) forces[k] = 2.0 * std::sin(0.1 * i + k);
      with.step(forces);
      without.step(forces);
      still_assisted.step(forces);
      same = same && bit_identical(with, without);
    }
    CHECK(same);
    // The check can fail: the weakest spring before the end already changes the motion.
    CHECK_FALSE(bit_identical(still_assisted, without));
  }
}

TEST_CASE("cart spring deflects by F / k0 under a constant force", "[curriculum]") {
  // k0 = 50 N/m, d0 = 5 N s/m on the cart; the joint spring k1 = 5 > m g l_c = 0.4905 N m
  // (d1 = 0.5) holds the otherwise unstable link, so the rest state is x = F / k0, phi = 0.
  const PendulumModel model = model_of(1);
  const Curriculum cl(Schedule::from_values("50,5", 1000), DecayFunction::exponential, 0.005, 0.1);
  const SpringDampers sd = cl.coefficients(0);
  REQUIRE(sd.stiffness == std::vector<double>{50, 5});
  REQUIRE(sd.damping[0] == Approx(5.0));
  PendulumBatch batch(model, 1);
  batch.set_spring_dampers(sd);
  const double F = 2.0;
  for (int i = 0; i < 1500; ++i) batch.integrate(&F);  // 30 s
  const auto s = batch.states().row(0);
  CHECK(s(0) == Approx(F / 50.0).margin(1e-3));  // +0.04 m: the spring pulls against F
  CHECK(std::abs(s(1)) < 1e-3);
  CHECK(std::abs(s(2)) < 1e-3);
  CHECK(std::abs(s(3)) < 1e-3);
}

TEST_CASE("a joint spring above m g l_c from the curriculum holds one link upright", "[curriculum]") {
  const PendulumModel model = model_of(1);
  const double mglc = 0.1 * 9.81 * 0.5;  // 0.4905 N m: the gravity torque per radian
  // Linear from k1 = 1 N m/rad to 0 at t = 1000: at t = 0 it holds, at t = 600 (k1 = 0.4) not.
  const Curriculum cl(Schedule::from_values("0,1", 1000), DecayFunction::linear);
  auto worst_angle = [&](long t) {
    PendulumBatch batch(model, 1);
    batch.set_spring_dampers(cl.coefficients(t));
    batch.states()(0, 1) = 0.05;
    const double zero = 0;
    double worst = 0;
    for (int i = 0; i < 1500 && worst < 1.0; ++i) {  // 30 s without control
      batch.integrate(&zero);
      worst = std::max(worst, std::abs(batch.states()(0, 1)));
    }
    return worst;
  };
  REQUIRE(cl.coefficients(0).stiffness[1] > mglc);
  CHECK(worst_angle(0) < 0.06);
  CHECK(worst_angle(0) < model.task().chi_phi);
  REQUIRE(cl.coefficients(600).stiffness[1] < mglc);
  CHECK(worst_angle(600) > 1.0);
}

TEST_CASE("apply() through the table steps exactly like coefficients() through the checks", "[curriculum]") {
  // Two batches over a whole two-stage schedule and past its end: one fed by apply() (the
  // table row, no per-value checks), one by coefficients() and the checked hand-over.
  const PendulumModel model = model_of(2);
  const Curriculum cl(Schedule::parse("1,16,4@30;0.5,3,1@60", 2));
  REQUIRE(cl.tabulated());
  PendulumBatch fast(model, 2, 5), checked(model, 2, 5), unassisted(model, 2, 5);
  fast.reset_all();
  checked.reset_all();
  unassisted.reset_all();
  SpringDampers scratch, sd;
  bool same = true;
  for (long t = 0; t < 80; ++t) {
    cl.apply(t, fast, scratch);
    cl.coefficients(t, sd);
    checked.set_spring_dampers(sd);
    same = same && fast.spring_dampers().stiffness == sd.stiffness &&
           fast.spring_dampers().damping == sd.damping;
    const double forces[2] = {3.0 * std::sin(0.2 * t), -2.0};
    fast.step(forces);
    checked.step(forces);
    unassisted.step(forces);
    same = same && bit_identical(fast, checked);
    fast.reset_done();
    checked.reset_done();
    unassisted.reset_done();
  }
  CHECK(same);
  CHECK_FALSE(bit_identical(fast, unassisted));  // the springs did act
}

TEST_CASE("a spring-damper table is checked once, when made", "[curriculum][validation]") {
  using Catch::Contains;
  CHECK_THROWS_WITH(SpringDamperTable(2, {1, 2, 3, 4, 5}), Contains("not a whole number of rows"));
  CHECK_THROWS_WITH(SpringDamperTable(2, {1, 2, 3, 4, 1, -0.5, 0, 0}),
                    Contains("row 1 stiffness 1 must be finite and >= 0"));
  CHECK_THROWS_WITH(SpringDamperTable(2, {1, 2, 3, std::nan("")}),
                    Contains("row 0 damping 1 must be finite and >= 0"));
  CHECK_THROWS_WITH(SpringDamperTable(1, {1, HUGE_VAL}), Contains("must be finite"));
  const SpringDamperTable table(2, {1, 2, 0.1, 0.2, 0, 0, 0, 0});
  CHECK(table.rows() == 2);
  CHECK(table.any(0));
  CHECK_FALSE(table.any(1));
  const PendulumModel m1 = model_of(1), m2 = model_of(2);  // a batch keeps a reference
  PendulumBatch one_link(m1, 1), two_links(m2, 1);
  one_link.set_spring_dampers(table, 0);
  CHECK(one_link.spring_dampers().stiffness == std::vector<double>{1, 2});
  CHECK(one_link.spring_dampers().damping == std::vector<double>{0.1, 0.2});
  CHECK_THROWS_WITH(one_link.set_spring_dampers(table, 2), Contains("has no row 2"));
  CHECK_THROWS_WITH(two_links.set_spring_dampers(table, 0), Contains("for 3 parts"));
}

TEST_CASE("a table row is read in place until the next hand-over, and a copied batch keeps its own", "[curriculum]") {
  const PendulumModel model = model_of(1);
  const SpringDamperTable table(2, {5, 3, 0.5, 0.3, 0, 0, 0, 0});
  const SpringDampers row0{{5, 3}, {0.5, 0.3}}, other{{1, 7}, {0.1, 0.7}};
  PendulumBatch by_row(model, 1, 9), by_checks(model, 1, 9);
  by_row.reset_all();
  by_checks.reset_all();
  by_row.set_spring_dampers(table, 0);
  by_checks.set_spring_dampers(row0);
  PendulumBatch row_copy = by_row;        // reads the same table row
  PendulumBatch checked_copy = by_checks;  // owns a copy of the coefficients
  by_checks.set_spring_dampers(other);     // must not reach checked_copy
  by_row.set_spring_dampers(other);        // a checked hand-over replaces the row
  PendulumBatch row0_fresh(model, 1, 9), other_fresh(model, 1, 9);
  row0_fresh.reset_all();
  other_fresh.reset_all();
  row0_fresh.set_spring_dampers(row0);
  other_fresh.set_spring_dampers(other);
  const double f = 2.0;
  for (PendulumBatch* b : {&by_row, &by_checks, &row_copy, &checked_copy, &row0_fresh, &other_fresh})
    for (int i = 0; i < 20; ++i) b->step(&f);
  CHECK(bit_identical(row_copy, row0_fresh));
  CHECK(bit_identical(checked_copy, row0_fresh));
  CHECK(bit_identical(by_row, other_fresh));
  CHECK(bit_identical(by_checks, other_fresh));
  CHECK_FALSE(bit_identical(row0_fresh, other_fresh));
  CHECK(row_copy.spring_dampers().stiffness == row0.stiffness);
  CHECK(by_row.spring_dampers().damping == other.damping);
}
