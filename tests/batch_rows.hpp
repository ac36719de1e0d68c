// One copy's state of a PendulumBatch as a vector and back, for tests that set and compare states.
#pragma once

#include <vector>

#include "nlinkrl/env/pendulum_batch.hpp"

namespace nlinkrl::test {

inline std::vector<double> state_row(const PendulumBatch& b, int copy = 0) {
  std::vector<double> s(b.state_dim());
  for (int i = 0; i < b.state_dim(); ++i) s[i] = b.states()(copy, i);
  return s;
}

inline void set_state_row(PendulumBatch& b, const std::vector<double>& s, int copy = 0) {
  for (size_t i = 0; i < s.size(); ++i) b.states()(copy, static_cast<int>(i)) = s[i];
}

}  // namespace nlinkrl::test
