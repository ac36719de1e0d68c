// Generalized-alpha time integration (Chung & Hulbert 1993) of M(q) q'' = f(q, q', F), in the
// form of Arnold & Bruls (2007) that Exudyn's implicit solver uses, for a batch of copies.
//
// With the spectral radius at infinite frequency rho_inf in [0, 1]:
//   alpha_m = (2 rho_inf - 1) / (rho_inf + 1),  alpha_f = rho_inf / (rho_inf + 1),
//   gamma = 1/2 - alpha_m + alpha_f,            beta = (1 - alpha_m + alpha_f)^2 / 4,
// one step of h from (q, v, qdd, a), a the algorithmic acceleration, is
//   (1 - alpha_m) a1 + alpha_m a = (1 - alpha_f) qdd1 + alpha_f qdd
//   q1 = q + h v + h^2 (1/2 - beta) a + h^2 beta a1
//   v1 = v + h (1 - gamma) a + h gamma a1
//   qdd1 = accelerations(q1, v1)        (ChainDynamics: the mass matrix solved, F held)
// an implicit equation for qdd1, solved per copy by a modified Newton iteration: the residual
// R(x) = x - accelerations(q1(x), v1(x)) is affine in q1 and v1, its Jacobian
// I - h^2 beta c A_q - h gamma c A_v (c = (1 - alpha_f)/(1 - alpha_m)) is taken once per step
// by forward differences in x (one derivative call per coordinate, all copies at once) and
// LU-factorised with partial pivoting; it is refreshed every kRefresh iterations.
//
// Each RL step is restarted from a = qdd = accelerations(q, v, F) with the step's force, as
// Exudyn's OpenAIGymInterfaceEnv does (IntegrateStep calls InitializeSolverInitialConditions,
// which computes the initial accelerations and copies them to the algorithmic ones): the batch
// state stays [q, q'], and resets, resumes and copies need nothing else. Within an RL step of
// S substeps, a is carried from substep to substep. The restart costs accuracy: a = qdd
// instead of qdd + (alpha_m - alpha_f) h q''' leaves a velocity error
// (gamma (1 - alpha_f)/(1 - alpha_m) - 1/2) h^2 q''' per restart (0.0024 h^2 q''' at
// rho_inf = 0.9, none at rho_inf = 1). With one step per RL step (the default) that error
// accumulates to first order in h and is a damping of the low frequencies that the
// uninterrupted scheme does not have (docs/physics.md); within a fixed RL step the substeps
// converge with order 2.
//
// Every operation is plain IEEE arithmetic in a fixed order; a copy's iteration stops on its
// own criterion and is then left untouched, so a copy's result does not depend on the others
// in the batch.
#pragma once

#include <cstdint>
#include <vector>

#include "nlinkrl/env/chain_dynamics.hpp"

namespace nlinkrl {

struct GeneralizedAlphaParams {
  double alpha_m, alpha_f, gamma, beta;
  static GeneralizedAlphaParams from_rho_inf(double rho_inf);
};

class GeneralizedAlpha {
 public:
  GeneralizedAlpha(const PendulumModel& model, int copies);

  // One RL step of model.dt() as model.substeps() generalized-alpha steps on the K x (2N+2)
  // column-major state, the force on each cart held. No allocation.
  void step(ChainDynamics& dynamics, double* state, const double* forces, const SpringDamperView* springs);

  // Derivative calls and Newton iterations (the most any copy needed, per substep), summed.
  std::int64_t derivative_calls() const { return calls_; }
  std::int64_t newton_iterations() const { return iterations_; }

  static constexpr int kMaxIterations = 50;
  static constexpr int kRefresh = 10;         // iterations between Jacobian updates
  static constexpr double kTolerance = 1e-10;  // |dx| <= kTolerance (1 + |x|), max norms

 private:
  // R = x - accelerations(qhat + bq x, vhat + bv x) for every copy (one derivative call).
  void residual(ChainDynamics& dynamics, const double* forces, const SpringDamperView* springs,
                const double* x, double* r);
  void jacobian(ChainDynamics& dynamics, const double* forces, const SpringDamperView* springs);

  const PendulumModel& model_;
  int n_, k_;  // coordinates per copy (N + 1), copies
  GeneralizedAlphaParams p_;
  double bq_ = 0, bv_ = 0;
  // Component-major K-wide rows, like the state: index i * K + k.
  std::vector<double> qhat_, vhat_, known_, a_, qdd_, x_, r_, r1_, dx_;
  std::vector<double> trial_, deriv_;  // K x (2N+2)
  std::vector<double> lu_;             // per copy n x n, row-major, copy-major
  std::vector<int> pivot_;             // per copy n
  std::vector<std::uint8_t> active_;
  std::int64_t calls_ = 0, iterations_ = 0;
};

}  // namespace nlinkrl
