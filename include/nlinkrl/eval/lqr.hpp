// Discrete-time LQR reference controller (the classical-control baseline for the zones).
// The Eigen model is linearised about the upright equilibrium (s = 0, F = 0) by central
// differences on ChainDynamics, discretised at the RL step h with a zero-order hold
// (exp([[A, B], [0, 0]] h)), and the discrete Riccati equation is iterated to convergence:
//   P = Q + Ad' P Ad - Ad' P Bd (R + Bd' P Bd)^-1 Bd' P Ad,   K = (R + Bd' P Bd)^-1 Bd' P Ad,
// u = -K s clamped to +-f_cart. Q = diag(q_pos for x and the angles, q_vel for the rates).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <torch/script.h>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/controller.hpp"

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

// TorchScript module "NlinkrlLqr": forward(states[B, D]) = clamp(-states K', +-force_max).
torch::jit::Module lqr_module(const Eigen::RowVectorXd& K, double force_max);
// Metadata: policy_meta(model, "lqr", "continuous") plus the design in meta["lqr"].
nlohmann::json lqr_meta(const PendulumModel& model, const LqrWeights& w, const LqrDesign& d);

// The same law in double precision, for tests.
class LinearController : public Controller {
 public:
  LinearController(Eigen::RowVectorXd K, double force_max) : K_(std::move(K)), fmax_(force_max) {}
  void forces(const Eigen::MatrixXd& states, Eigen::VectorXd& forces) override {
    forces = (-(states * K_.transpose())).array().max(-fmax_).min(fmax_).matrix();
  }

 private:
  Eigen::RowVectorXd K_;
  double fmax_;
};

}  // namespace nlinkrl
