// Which norm the test error of paper 2.3 takes (DESIGN.md "Evaluation protocol"):
//   positions  e = max_{i >= 3/4 n_eval} ||q_i||_inf, q = [x, phi1..phiN]: the paper's Eq. 3
//              (Fig. 1: s = q), the default;
//   state      the same over the full state [q, qdot]: this project's reading before
//              2026-12-16, kept so old results can be reproduced.
// The blow-up check is on the full state under both. Header-only: the LibTorch-free config
// code reads and validates the name too.
#pragma once

#include <string>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

enum class TestError { kPositions, kState };

inline const char* test_error_name(TestError e) { return e == TestError::kState ? "state" : "positions"; }

// `what` names the setting in the error: "eval.test_error", "--test-error", ...
inline TestError parse_test_error(const std::string& text, const std::string& what) {
  for (TestError e : {TestError::kPositions, TestError::kState})
    if (text == test_error_name(e)) return e;
  throw UserError(fmt::format("{} must be positions or state, got '{}'", what, text));
}

}  // namespace nlinkrl
