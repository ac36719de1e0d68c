// evaluate_sets: several sets of tests stepped as one batch must judge each set exactly as
// evaluate_from does alone, and stop where the sets in order would have stopped (the training
// gate's confirmation sets rely on it for bit-identical trainings).
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "linear_controller.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/eval/lqr.hpp"
#include "nlinkrl/util/error.hpp"

using namespace nlinkrl;

namespace {

void require_same_result(const EvalResult& a, const EvalResult& b) {
  CHECK(a.tests == b.tests);
  CHECK(a.passed == b.passed);
  CHECK(a.failed == b.failed);
  CHECK(a.pass == b.pass);
  CHECK(a.stopped_early == b.stopped_early);
  CHECK(a.steps == b.steps);
  CHECK(a.blew_up == b.blew_up);
  REQUIRE(a.errors.size() == b.errors.size());
  for (size_t k = 0; k < a.errors.size(); ++k) {
    INFO("test " << k);
    if (std::isnan(a.errors[k])) CHECK(std::isnan(b.errors[k]));
    else CHECK(a.errors[k] == b.errors[k]);  // bit for bit, not approximately
  }
}

struct SetsCase {
  PendulumModel model;
  EvalProtocol protocol;
  std::vector<Eigen::MatrixXd> sets;
  Eigen::MatrixXd all;
  std::vector<int> sizes;
};

// 2 links under LQR: sets from a small box pass, a set from a wide box fails some tests.
SetsCase sets_case(const std::vector<double>& boxes) {
  ModelOptions o;
  o.links = 2;
  SetsCase c{PendulumModel(o), EvalProtocol{}, {}, {}, {}};
  c.protocol = EvalProtocol::of(c.model);
  c.protocol.n_test = 12;
  c.protocol.n_eval = 400;
  c.protocol.stop_early = true;
  Eigen::Index rows = 0;
  for (size_t i = 0; i < boxes.size(); ++i) {
    EvalProtocol p = c.protocol;
    p.x_init = boxes[i];
    c.sets.push_back(test_initial_states(c.model, p, 100 + i));
    c.sizes.push_back(static_cast<int>(c.sets.back().rows()));
    rows += c.sets.back().rows();
  }
  c.all.resize(rows, c.model.state_dim());
  rows = 0;
  for (const auto& m : c.sets) {
    c.all.middleRows(rows, m.rows()) = m;
    rows += m.rows();
  }
  return c;
}

}  // namespace

TEST_CASE("evaluate_sets judges each set as alone and stops after the first that fails", "[eval][evaluate_sets]") {
  SetsCase c = sets_case({0.01, 0.02, 0.6, 0.01});
  LinearController lqr(design_lqr(c.model).K, c.model.task().force_max);
  std::vector<EvalResult> alone;
  for (const auto& m : c.sets) alone.push_back(evaluate_from(c.model, lqr, c.protocol, m));
  // The case is what it claims: sets 0 and 1 pass, set 2 fails early, set 3 would pass.
  REQUIRE(alone[0].pass);
  REQUIRE(alone[1].pass);
  REQUIRE_FALSE(alone[2].pass);
  REQUIRE(alone[2].stopped_early);
  REQUIRE(alone[3].pass);

  const auto together = evaluate_sets(c.model, lqr, c.protocol, c.all, c.sizes);
  REQUIRE(together.size() == 3);  // set 3 is not needed once set 2 fails
  for (size_t i = 0; i < together.size(); ++i) {
    INFO("set " << i);
    require_same_result(together[i], alone[i]);
  }

  // Without early stopping every set runs to the end, still each as alone.
  c.protocol.stop_early = false;
  const auto full = evaluate_sets(c.model, lqr, c.protocol, c.all, c.sizes);
  REQUIRE(full.size() == 4);
  for (size_t i = 0; i < full.size(); ++i) {
    INFO("set " << i << " without early stop");
    require_same_result(full[i], evaluate_from(c.model, lqr, c.protocol, c.sets[i]));
  }
}

TEST_CASE("evaluate_sets: a failing first set is the only result; sets that all pass are all reported",
          "[eval][evaluate_sets]") {
  SetsCase failing = sets_case({0.6, 0.01});
  LinearController lqr(design_lqr(failing.model).K, failing.model.task().force_max);
  const auto first = evaluate_sets(failing.model, lqr, failing.protocol, failing.all, failing.sizes);
  REQUIRE(first.size() == 1);
  require_same_result(first[0], evaluate_from(failing.model, lqr, failing.protocol, failing.sets[0]));
  CHECK_FALSE(first[0].pass);

  SetsCase passing = sets_case({0.01, 0.02, 0.03});
  const auto all = evaluate_sets(passing.model, lqr, passing.protocol, passing.all, passing.sizes);
  REQUIRE(all.size() == 3);
  for (size_t i = 0; i < all.size(); ++i) {
    CHECK(all[i].pass);
    require_same_result(all[i], evaluate_from(passing.model, lqr, passing.protocol, passing.sets[i]));
  }
}

TEST_CASE("evaluate_sets: with observation noise each set's tests draw the streams they draw alone",
          "[eval][evaluate_sets][sensor]") {
  SetsCase c = sets_case({0.02, 0.02});
  c.protocol.sensor.noise = {2e-3};
  c.protocol.sensor.delay = 1;
  c.protocol.stop_early = false;
  LinearController lqr(design_lqr(c.model).K, c.model.task().force_max);
  const auto together = evaluate_sets(c.model, lqr, c.protocol, c.all, c.sizes, 7);
  REQUIRE(together.size() == 2);
  for (size_t i = 0; i < 2; ++i) require_same_result(together[i], evaluate_from(c.model, lqr, c.protocol, c.sets[i], 7));
  // The noise matters: without it the errors differ (so the comparison above can fail).
  EvalProtocol quiet = c.protocol;
  quiet.sensor = {};
  CHECK(evaluate_from(c.model, lqr, quiet, c.sets[0]).errors != together[0].errors);
}

TEST_CASE("evaluate_sets refuses sets that do not add up to the states", "[eval][evaluate_sets]") {
  SetsCase c = sets_case({0.01, 0.01});
  LinearController lqr(design_lqr(c.model).K, c.model.task().force_max);
  CHECK_THROWS_AS(evaluate_sets(c.model, lqr, c.protocol, c.all, {12, 11}), UserError);
  CHECK_THROWS_AS(evaluate_sets(c.model, lqr, c.protocol, c.all, {12, 13}), UserError);
  CHECK_THROWS_AS(evaluate_sets(c.model, lqr, c.protocol, c.all, {24, 0}), UserError);
}
