// Which norm the test error of paper 2.3 takes (DESIGN.md "Evaluation protocol"):
//   positions  e = max_{i >= 3/4 n_eval} ||q_i||_inf, q = [x, phi1..phiN]: the paper's Eq. 3
//              (Fig. 1: s = q), the default;
//   state      the same over the full state [q, qdot]: an earlier reading of this project,
//              kept so old results can be reproduced;
//   cart-and-last  max(|x|, |phi_N|): the cart and the last link only, as the authors'
//              training library measures it.
// The blow-up check is on the full state under both. Header-only: the LibTorch-free config
// code reads and validates the name too.
#pragma once

#include <array>
#include <string>

#include "nlinkrl/util/choice.hpp"

namespace nlinkrl {

enum class TestError { kPositions, kState, kCartAndLast };
template <>
struct ChoiceNames<TestError> {
  static constexpr std::array<const char*, 3> names{"positions", "state", "cart-and-last"};
};

inline const char* test_error_name(TestError e) { return Choice<TestError>(e).name(); }

// `what` names the setting in the error: "eval.test_error", "--test-error", ...
inline TestError parse_test_error(const std::string& text, const std::string& what) {
  return Choice<TestError>::parse(text, what);
}

}  // namespace nlinkrl
