// Joint friction against an independent fact, the work-energy theorem: without force or
// springs, the energy lost (PendulumModel::energy, from the kinematics, not the dynamics'
// coefficients) equals the friction work  integral of sum_j f_rel m_j g L_j sgn_eps(w_j) w_j dt
// (sgn_eps = tanh(w/eps), or w/eps clipped to +-1 by the linear law)
// with w_j the RELATIVE joint velocity (DESIGN: torque f_rel m g L opposing it). A wrong
// magnitude, sign, absolute instead of relative velocity, or a wrong map of the joint torques
// to the links breaks the balance; "friction only removes energy" would miss most of these.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/eval/lqr.hpp"
#include "linear_controller.hpp"

using namespace nlinkrl;

TEST_CASE("friction work equals the energy lost (work-energy theorem)", "[env][friction]") {
  for (const std::string law : {"tanh", "linear"}) {
    for (int links : {1, 2, 3}) {
      ModelOptions o;
      o.links = links;
      o.friction = 0.02;
      o.friction_law = law;
      o.dt = 0.001;  // fine steps: the work integral below is a trapezoid rule over dt
      o.substeps = 2;
      const PendulumModel model(o);
      PendulumBatch batch(model, 1);
      // Relative velocities of different signs and sizes, so that relative and absolute
      // velocities differ and the eps-smoothing is saturated (|w| >> eps = 0.01 rad/s).
      const double phi[] = {0.2, -0.3, 0.25}, w[] = {1.2, -2.0, 1.5};
      for (int j = 0; j < links; ++j) {
        batch.states()(0, 1 + j) = phi[j];
        batch.states()(0, links + 2 + j) = w[j];
      }
      batch.states()(0, links + 1) = 0.3;  // cart moving too
      const double torque = 0.02 * 0.1 * 9.81 * 1.0;  // f_rel m g L of DESIGN's default link
      auto state = [&] {
        std::vector<double> s(model.state_dim());
        for (int i = 0; i < model.state_dim(); ++i) s[i] = batch.states()(0, i);
        return s;
      };
      auto power = [&](const std::vector<double>& s) {  // dissipated, W
        double p = 0;
        for (int j = 0; j < links; ++j) {
          const double wj = s[links + 2 + j];
          const double r = wj / o.friction_eps;  // the law's regularised sign(w)
          p += torque * (law == "tanh" ? std::tanh(r) : std::clamp(r, -1.0, 1.0)) * wj;
        }
        return p;
      };
      std::vector<double> s = state();
      const double e0 = model.energy(s.data());
      double work = 0, p0 = power(s);
      const double zero = 0;
      for (int step = 0; step < 300; ++step) {  // 0.3 s
        batch.integrate(&zero);
        s = state();
        const double p1 = power(s);
        work += 0.5 * (p0 + p1) * o.dt;
        p0 = p1;
      }
      const double lost = e0 - model.energy(s.data());
      INFO(law << " law, links = " << links << ": energy lost " << lost << " J, friction work " << work << " J");
      CHECK(work > 0.005);  // friction did something measurable
      CHECK(std::abs(lost - work) <= 2e-3 * work);
    }
  }
}

// Why the 2-link zones under friction are empty (docs/zones.md): near rest the smoothed
// Coulomb torque is a stiff joint damper, f_rel m g L / eps = 0.98 N m s/rad at f_rel = 0.01,
// eps = 0.01 rad/s, and the frictionless LQR gain is unstable on that linearised system;
// the gain designed on it is stable. Prints the spectral radii.
TEST_CASE("friction near rest is a joint damper that the frictionless LQR gain cannot handle", "[friction][lqr]") {
  ModelOptions o;
  o.links = 2;
  const LqrDesign plain = design_lqr(PendulumModel(o));
  for (double f : {0.01, 0.02}) {
    o.friction = f;
    const PendulumModel model(o);
    const LqrDesign aware = design_lqr(model);  // Ad, Bd of the system with friction
    LqrDesign mixed = aware;
    mixed.K = plain.K;
    const double rho_mixed = closed_loop_moduli(mixed).maxCoeff();
    const double rho_aware = closed_loop_moduli(aware).maxCoeff();
    WARN("f_rel = " << f << ": spectral radius with the frictionless gain " << rho_mixed
                    << ", with the gain designed with friction " << rho_aware);
    CHECK(rho_mixed > 1.0);
    CHECK(rho_aware < 1.0);
  }
}

// The failure comes from the near-rest damping f_rel m g L / eps, not from friction as such:
// the same Coulomb torque with a 100x wider smoothing (eps = 1 rad/s) leaves the frictionless
// LQR working. Evaluation of the 2.3 protocol, 10 tests, 2 links, f_rel = 0.01.
TEST_CASE("the empty friction zone depends on the smoothing eps", "[friction][lqr]") {
  ModelOptions o;
  o.links = 2;
  const LqrDesign plain = design_lqr(PendulumModel(o));
  auto passed = [&](double eps) {
    ModelOptions f = o;
    f.friction = 0.01;
    f.friction_eps = eps;
    const PendulumModel model(f);
    LinearController c(plain.K, model.task().force_max);
    EvalProtocol p = EvalProtocol::of(model);
    p.n_test = 10;
    const EvalResult r = evaluate(model, c, p, 12345);
    double worst = 0;
    for (double e : r.errors) worst = std::max(worst, std::isfinite(e) ? e : 1e9);
    WARN("eps = " << eps << " rad/s: " << r.passed << "/10 passed, worst error " << worst);
    return r.passed;
  };
  CHECK(passed(0.01) == 0);
  CHECK(passed(1.0) == 10);
}
