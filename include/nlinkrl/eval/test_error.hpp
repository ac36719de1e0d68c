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

#include <string>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

enum class TestError { kPositions, kState, kCartAndLast };

inline const char* test_error_name(TestError e) {
  switch (e) {
    case TestError::kState: return "state";
    case TestError::kCartAndLast: return "cart-and-last";
    default: return "positions";
  }
}

// `what` names the setting in the error: "eval.test_error", "--test-error", ...
inline TestError parse_test_error(const std::string& text, const std::string& what) {
  for (TestError e : {TestError::kPositions, TestError::kState, TestError::kCartAndLast})
    if (text == test_error_name(e)) return e;
  throw UserError(fmt::format("{} must be positions, state or cart-and-last, got '{}'", what, text));
}

}  // namespace nlinkrl
