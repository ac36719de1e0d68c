// The LQR reference: stable closed loop of the linear discrete model, and the exported
// TorchScript controller passes the 2.3 test on the nonlinear model for N = 1, 2, 3.
#include <string>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include <Eigen/Dense>

#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/eval/lqr.hpp"
#include "nlinkrl/io/lqr_policy.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/util/eigenvalues.hpp"
#include "nlinkrl/util/error.hpp"
#include "linear_controller.hpp"

using namespace nlinkrl;

TEST_CASE("the linearisation of a 1-link pendulum matches the hand-derived one", "[lqr]") {
  const PendulumModel model(ModelOptions{});
  Eigen::MatrixXd A, B;
  linearise_upright(model, A, B);
  // M = 1.1, a = m lc = 0.05, b = I = 0.05: xdd = (b F - a g a phi ... ) / (M b - a^2)
  const double M = 1.1, a = 0.05, b = 0.05, g = 9.81, det = M * b - a * a;
  CHECK(A(2, 1) == Approx(a * a * g / det).epsilon(1e-6));   // xdd / phi
  CHECK(A(3, 1) == Approx(M * a * g / det).epsilon(1e-6));   // phidd / phi
  CHECK(B(2, 0) == Approx(b / det).epsilon(1e-6));
  CHECK(B(3, 0) == Approx(a / det).epsilon(1e-6));
  CHECK(A(0, 2) == Approx(1.0));
  CHECK(A(1, 3) == Approx(1.0));
}

TEST_CASE("LQR closed loop is stable and passes the 2.3 test for N = 1, 2, 3", "[lqr]") {
  use_threads(1);
  for (int n = 1; n <= 3; ++n) {
    ModelOptions o;
    o.links = n;
    const PendulumModel model(o);
    const LqrDesign d = design_lqr(model);
    INFO(n << " links, spectral radius " << d.spectral_radius);
    const Eigen::VectorXd moduli = closed_loop_moduli(d);
    CHECK(moduli.size() == model.state_dim());
    CHECK(moduli.maxCoeff() < 1.0);
    // The open loop is unstable (so the check above means something).
    CHECK(eigenvalues(d.Ad).cwiseAbs().maxCoeff() > 1.0);

    // The exported TorchScript file on the nonlinear model, x_init = 0.05.
    TorchScriptController c(lqr_module(d.K, model.task().force_max));
    EvalProtocol p = EvalProtocol::of(model);
    p.n_test = 20;
    p.x_init = 0.05;
    const EvalResult r = evaluate(model, c, p, 4242 + n);
    CHECK(r.passed == r.tests);
    CHECK(r.pass);
  }
}

// The 4-link row's x_init (docs/robust.md, "4 links"): the LQR reference passes every test of
// the row's own protocol, and fails many from the 1-3-link rows' +-0.05, so the narrower range
// is what makes the row a task a controller can meet, not a weaker test.
TEST_CASE("4 links: LQR passes the row's tests from +-0.01 and fails many from +-0.05", "[lqr]") {
  use_threads(1);
  ModelOptions o;
  o.links = 4;
  const PendulumModel model(o);
  REQUIRE(model.task().x_init == 0.01);
  const LqrDesign d = design_lqr(model);
  REQUIRE(closed_loop_moduli(d).maxCoeff() < 1.0);
  LinearController c(d.K, model.task().force_max);
  EvalProtocol p = EvalProtocol::of(model);
  REQUIRE(p.n_test == 70);
  p.n_test = 140;
  const EvalResult row = evaluate(model, c, p, 4004);
  CHECK(row.passed == row.tests);
  p.x_init = 0.05;
  const EvalResult wide = evaluate(model, c, p, 4004);
  CHECK(wide.passed < wide.tests * 3 / 4);
}

TEST_CASE("the LQR policy file round-trips and clamps to f_cart", "[lqr]") {
  ModelOptions o;
  o.links = 2;
  const PendulumModel model(o);
  const LqrDesign d = design_lqr(model);
  const std::string path = "/tmp/nlinkrl-test-lqr-" + std::to_string(::getpid()) + ".pt";
  save_policy(path, lqr_module(d.K, model.task().force_max), lqr_meta(model, LqrWeights{}, d));
  ScriptPolicy p = load_script_policy(path);
  CHECK(p.meta.at("kind") == "lqr");
  CHECK(p.meta.at("links") == 2);
  CHECK(p.meta.at("lqr").at("R").get<double>() == Approx(0.1));
  TorchScriptController c(p.module);
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(3, 6);
  s(0, 1) = 1e-3;
  s(1, 1) = 10.0;
  s(2, 1) = -10.0;
  Eigen::VectorXd f;
  c.forces(s, f);
  CHECK(f[0] == Approx(-d.K[1] * 1e-3).epsilon(1e-5));
  CHECK(std::abs(f[1]) == Approx(40.0));
  CHECK(std::abs(f[2]) == Approx(40.0));
  CHECK_THROWS_AS(require_links(p, 3), UserError);
  std::remove(path.c_str());
}

TEST_CASE("bad LQR weights are a UserError", "[lqr][errors]") {
  const PendulumModel model(ModelOptions{});
  LqrWeights w;
  w.r = 0;
  CHECK_THROWS_AS(design_lqr(model, w), UserError);
}
