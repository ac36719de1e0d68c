#include "nlinkrl/eval/lqr.hpp"

#include <cmath>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "nlinkrl/env/chain_dynamics.hpp"
#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/eigenvalues.hpp"

namespace nlinkrl {

void linearise_upright(const PendulumModel& model, Eigen::MatrixXd& A, Eigen::MatrixXd& B, double eps) {
  const int d = model.state_dim();
  ChainDynamics dyn(model, 1);
  Eigen::VectorXd s = Eigen::VectorXd::Zero(d), dp(d), dm(d);
  A.resize(d, d);
  B.resize(d, 1);
  double f = 0;
  for (int i = 0; i < d; ++i) {
    s[i] = eps;
    dyn.derivative(s.data(), &f, nullptr, dp.data());
    s[i] = -eps;
    dyn.derivative(s.data(), &f, nullptr, dm.data());
    s[i] = 0;
    A.col(i) = (dp - dm) / (2 * eps);
  }
  f = eps;
  dyn.derivative(s.data(), &f, nullptr, dp.data());
  f = -eps;
  dyn.derivative(s.data(), &f, nullptr, dm.data());
  B.col(0) = (dp - dm) / (2 * eps);
}

LqrDesign design_lqr(const PendulumModel& model, const LqrWeights& w) {
  if (!(w.q_pos > 0) || !(w.q_vel >= 0) || !(w.r > 0) || !std::isfinite(w.q_pos + w.q_vel + w.r))
    throw UserError(fmt::format("LQR weights need q_pos > 0, q_vel >= 0, r > 0 (got {:g}, {:g}, {:g})", w.q_pos,
                                w.q_vel, w.r));
  const int d = model.state_dim();
  const int n = model.links();
  LqrDesign r;
  linearise_upright(model, r.A, r.B);
  const double h = model.dt();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(d + 1, d + 1);
  aug.topLeftCorner(d, d) = r.A * h;
  aug.topRightCorner(d, 1) = r.B * h;
  const Eigen::MatrixXd e = aug.exp();
  r.Ad = e.topLeftCorner(d, d);
  r.Bd = e.topRightCorner(d, 1);
  r.Q = Eigen::MatrixXd::Zero(d, d);
  for (int i = 0; i <= n; ++i) r.Q(i, i) = w.q_pos;
  for (int i = n + 1; i < d; ++i) r.Q(i, i) = w.q_vel;
  r.R = w.r;
  Eigen::MatrixXd P = r.Q;
  const int max_iter = 2000000;
  for (r.iterations = 1; r.iterations <= max_iter; ++r.iterations) {
    const Eigen::MatrixXd PB = P * r.Bd;                      // d x 1
    const double s = r.R + (r.Bd.transpose() * PB)(0, 0);
    const Eigen::MatrixXd PA = P * r.Ad;
    Eigen::MatrixXd next = r.Q + r.Ad.transpose() * PA -
                           (r.Ad.transpose() * PB) * (PB.transpose() * r.Ad) / s;
    next = 0.5 * (next + next.transpose());
    const double change = (next - P).norm() / std::max(1.0, next.norm());
    P = next;
    if (!std::isfinite(change)) break;
    if (change < 1e-13) break;
  }
  if (r.iterations > max_iter || !P.allFinite())
    throw UserError(fmt::format("the LQR Riccati iteration did not converge for {}", model.describe()));
  r.P = P;
  const double s = r.R + (r.Bd.transpose() * P * r.Bd)(0, 0);
  r.K = (r.Bd.transpose() * P * r.Ad) / s;
  r.spectral_radius = closed_loop_moduli(r).maxCoeff();
  return r;
}

Eigen::VectorXd closed_loop_moduli(const LqrDesign& d) {
  const Eigen::MatrixXd cl = d.Ad - d.Bd * d.K;
  return eigenvalues(cl).cwiseAbs();
}


}  // namespace nlinkrl
