// Discrete-time LQR reference controller (the classical-control baseline for the zones).
// The Eigen model is linearised about the upright equilibrium (s = 0, F = 0) by central
// differences on ChainDynamics, discretised at the RL step h with a zero-order hold
// (exp([[A, B], [0, 0]] h)), and the discrete Riccati equation is iterated to convergence:
//   P = Q + Ad' P Ad - Ad' P Bd (R + Bd' P Bd)^-1 Bd' P Ad,   K = (R + Bd' P Bd)^-1 Bd' P Ad,
// u = -K s clamped to +-f_cart. Q = diag(q_pos for x and the angles, q_vel for the rates).
#pragma once

#include <Eigen/Core>

#include "nlinkrl/env/pendulum_model.hpp"

namespace nlinkrl {

struct LqrWeights {
  double q_pos = 1.0;  // Q entries of x, phi_1..phi_N
  double q_vel = 0.1;  // Q entries of xdot, phidot_1..phidot_N
  double r = 0.1;      // R (force, N^-2)
};

struct LqrDesign {
  Eigen::MatrixXd A, B;    // continuous linearisation: sdot = A s + B F
  Eigen::MatrixXd Ad, Bd;  // zero-order-hold discretisation at h
  Eigen::MatrixXd Q, P;    // weight and Riccati solution
  double R = 0;
  Eigen::RowVectorXd K;    // u = -K s
  int iterations = 0;
  double spectral_radius = 0;  // of Ad - Bd K
};

// sdot = A s + B F about the upright, by central differences (step eps).
void linearise_upright(const PendulumModel& model, Eigen::MatrixXd& A, Eigen::MatrixXd& B, double eps = 1e-6);
// Throws UserError when the Riccati iteration does not converge.
LqrDesign design_lqr(const PendulumModel& model, const LqrWeights& w = {});
// Eigenvalue moduli of Ad - Bd K.
Eigen::VectorXd closed_loop_moduli(const LqrDesign& d);

}  // namespace nlinkrl
