// A policy's fast forward (eval/mlp_controller) as one self-contained C99 header, for a
// microcontroller or any C program: the weights as static const arrays, the observation
// normaliser and the force clamp or the discrete head, and two entry points
//   void nlinkrl_policy(const double state[D], double *force);   all arithmetic in double
//   void nlinkrl_policy_f(const float state[D], float *force);   the fast path's own float sums
// with D = 2N + 2. No heap, no mutable static data, nothing beyond <math.h>.
// The float variant repeats util/fixed_dense's summation order, fixed::tanh and the
// normaliser's formula, so it gives the forces nlinkrl evaluated, bit for bit, when compiled
// without -ffast-math and without fused multiply-adds (-ffp-contract=off).
#pragma once

#include <string>
#include <vector>

#include "nlinkrl/eval/mlp_controller.hpp"

namespace nlinkrl {

struct CHeaderInfo {
  std::string source;                   // the policy file's name, for the header's comment
  std::string system;                   // PendulumModel::describe()
  std::string kind, action;             // meta.json's "ppo" / "lqr", "continuous" / "discrete"
  std::vector<std::string> state_names;  // x, phi1.., xdot, phi1dot..
  double force_max = 0;                 // f_cart, N
};

// The header's text. UserError when a weight or normaliser value is not finite.
std::string c_header(const MlpController& policy, const CHeaderInfo& info);

}  // namespace nlinkrl
