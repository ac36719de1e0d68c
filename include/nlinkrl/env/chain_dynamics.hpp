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
// tau_j = -k_j phi_j - d_j phidot_j - f_rel m_j g L_j sgn_eps(phidot_j) (acting on the
// relative angle phi_j) to the absolute angles; sgn_eps(w) = tanh(w / eps) or, by the linear
// law, w / eps clipped to [-1, 1]. The (N+1)x(N+1) mass matrix is symmetric
// positive definite and is solved by an LDL^T factorisation per copy (D_0 = M; the other
// pivots are inverted once and multiplied); then phiddot_j = thetaddot_j - thetaddot_{j-1}.
//
// Layout: states and derivatives are K x (2N+2) column-major arrays, so every state
// component is contiguous across copies. The work runs on blocks of copies side by side in one
// vector register: two with SSE2 (x86-64's baseline), four with AVX2 (K >= 3) and eight with
// AVX-512F (K >= 5) where fixed::kernels() allows (NLINKRL_KERNELS=sse2 keeps two); the scratch
// rows are padded to blocks of eight. Every lane runs exactly the same element-wise IEEE operations (no
// contraction), so a copy's result does not depend on its position in the batch, on K or on
// the width:
//   pass 1: sin and cos of the absolute angles with a vectorised Cody-Waite reduction and
//           fdlibm's polynomials (within 0.8 ulp; libm for |theta| >= 2^16 or non-finite),
//           into link-major scratch rows; the friction's sgn_eps, copy by copy;
//   pass 2: mass matrix, right-hand side and LDL^T solve, fully unrolled for N <= 4 (other N
//           run the same loops one copy at a time); without springs and friction the torque
//           terms are compiled out; a batch of one copy has its own variant with constant
//           offsets; the model constants are read from memory where used, not held in
//           registers that would spill.
#pragma once

#include <vector>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/env/spring_dampers.hpp"
#include "nlinkrl/util/fixed_dense.hpp"  // NLINKRL_HAVE_AVX2_KERNELS

namespace nlinkrl {

class ChainDynamics {
 public:
  ChainDynamics(const PendulumModel& model, int copies);

  // deriv = d/dt state for every copy, given the horizontal force on each cart [N].
  // springs may be null (no curriculum). No allocation.
  void derivative(const double* state, const double* force, const SpringDamperView* springs,
                  double* deriv);

  int copies() const { return k_; }
  int lanes() const { return lanes_; }  // copies per vector register (2, 4 or 8; no value depends on it)

 private:
  // L: copies per vector register (2: SSE2; 4: AVX2 and 8: AVX-512F, each in its entry's target).
  // Every step below is inlined into its entry point (derivative or derivative_avx2), so it is
  // compiled for that entry's instruction set.
  template <int L>
  [[gnu::always_inline]] void derivative_at(const double* state, const double* force, const SpringDamperView* springs,
                     double* deriv);
#if NLINKRL_HAVE_AVX2_KERNELS
  [[gnu::target("avx2")]] void derivative_avx2(const double* state, const double* force,
                                                const SpringDamperView* springs, double* deriv);
  [[gnu::target("avx512f")]] void derivative_avx512(const double* state, const double* force,
                                                    const SpringDamperView* springs, double* deriv);
#endif
  template <int NT, int L>
  [[gnu::always_inline]] void derivative_impl(const double* state, const double* force, const SpringDamperView* springs,
                       double* deriv);
  // kSprings / kFriction: which joint torques exist (none: the unassisted, frictionless chain).
  // KT = 1: exactly one copy (the paper's setting), so every offset is a constant; 0: any K.
  template <int NT, bool kSprings, bool kFriction, int KT, int L>
  [[gnu::always_inline]] void accelerations(const double* state, const double* force, const SpringDamperView* springs,
                     double* deriv);

  const PendulumModel& model_;
  int n_, k_;
  int padded_;                            // K rounded up to whole blocks of the widest vector
  int lanes_;                             // copies per vector register: 2, 4 or 8
  std::vector<double> sin_, cos_, sign_;  // N x padded_ scratch (link-major); sign_: friction's sign(w)
  std::vector<double> lane_consts_;       // model constants, once per vector lane
};

}  // namespace nlinkrl
