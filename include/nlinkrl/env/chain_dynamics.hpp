// Forward dynamics of a planar serial chain of N links on a cart, for a batch of copies.
//
// Algorithm: closed-form Lagrange equations in absolute link angles theta_k = phi_1 + .. + phi_k.
// With s_k = sin theta_k, c_k = cos theta_k, omega_k = thetadot_k and the constants
//   M = M_cart + sum_j m_j,  mu_k = sum_{j>k} m_j,  a_k = m_k l_c,k + L_k mu_k,
//   b_kk = I_k + L_k^2 mu_k,  b_kl = b_lk = L_k a_l (k < l),
// the equations of motion are
//   M xddot - sum_k a_k c_k thetaddot_k            = Q_x - sum_k a_k s_k omega_k^2
//   -a_k c_k xddot + sum_l b_kl cos(theta_k - theta_l) thetaddot_l
//                   = Q_k + g a_k s_k - sum_l b_kl sin(theta_k - theta_l) omega_l^2
// where Q_x = F - k_0 x - d_0 xdot and Q_k = tau_k - tau_{k+1} maps the joint torques
// tau_j = -k_j phi_j - d_j phidot_j - f_rel m_j g L_j tanh(phidot_j / eps) (acting on the
// relative angle phi_j) to the absolute angles. The (N+1)x(N+1) mass matrix is symmetric
// positive definite and is solved by an LDL^T factorisation per copy; then
// phiddot_j = thetaddot_j - thetaddot_{j-1}.
//
// Layout: states and derivatives are K x (2N+2) column-major arrays, so every state
// component is contiguous across copies and the arithmetic pass vectorises over copies.
#pragma once

#include <vector>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/env/spring_dampers.hpp"

namespace nlinkrl {

class ChainDynamics {
 public:
  ChainDynamics(const PendulumModel& model, int copies);

  // deriv = d/dt state for every copy, given the horizontal force on each cart [N].
  // springs may be null (no curriculum). No allocation.
  void derivative(const double* state, const double* force, const SpringDampers* springs,
                  double* deriv);

  int copies() const { return k_; }

 private:
  template <int NT>
  void derivative_impl(const double* state, const double* force, const SpringDampers* springs,
                       double* deriv);

  const PendulumModel& model_;
  int n_, k_;
  std::vector<double> sin_, cos_, omega_, tanh_;  // N x K scratch (link-major)
};

}  // namespace nlinkrl
