// One copy's state of a PendulumBatch as a vector, for tests that compare states.
#pragma once

#include <vector>

#include "nlinkrl/env/pendulum_batch.hpp"

namespace nlinkrl::test {

inline std::vector<double> state_row(const PendulumBatch& b, int copy = 0) {
  std::vector<double> s(b.state_dim());
  for (int i = 0; i < b.state_dim(); ++i) s[i] = b.states()(copy, i);
  return s;
}

}  // namespace nlinkrl::test
