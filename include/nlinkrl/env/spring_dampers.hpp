// Spring-damper coefficients of the curriculum (paper 2.5): one translational element between
// cart and ground (index 0) and one rotational element per joint (index j = 1..N):
//   F_0 = -k_0 x - d_0 xdot,   tau_j = -k_j phi_j - d_j phidot_j.
#pragma once

#include <limits>
#include <vector>

namespace nlinkrl {

// A usable coefficient: finite and >= 0 (NaN fails both comparisons). Branch-free.
inline bool valid_coefficient(double x) {
  return (x >= 0.0) & (x <= std::numeric_limits<double>::max());
}

struct SpringDampers {
  std::vector<double> stiffness;  // k_0 [N/m], k_1..k_N [N m/rad]; empty = none
  std::vector<double> damping;    // d_0 [N s/m], d_1..d_N [N m s/rad]; empty = none

  bool empty() const { return stiffness.empty() && damping.empty(); }
  // True when every coefficient is zero (the unassisted system).
  bool all_zero() const {
    for (double v : stiffness) if (v != 0.0) return false;
    for (double v : damping) if (v != 0.0) return false;
    return true;
  }
};

// What the dynamics read: N + 1 stiffness and N + 1 damping values, already checked, held
// elsewhere (a SpringDampers or a row of a SpringDamperTable); null = none of that kind.
struct SpringDamperView {
  const double* stiffness = nullptr;
  const double* damping = nullptr;
};

}  // namespace nlinkrl
