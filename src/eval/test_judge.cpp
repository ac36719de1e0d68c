#include "nlinkrl/eval/test_judge.hpp"

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

TestJudge::TestJudge(const EvalProtocol& p, int state_dim)
    : n_eval_(p.n_eval),
      tail_start_((3 * p.n_eval + 3) / 4),  // first step i >= 3/4 n_eval
      dim_(state_dim),
      judged_(p.test_error == TestError::kPositions ? state_dim / 2
              : p.test_error == TestError::kCartAndLast ? 1
                                                        : state_dim),
      last_link_(p.test_error == TestError::kCartAndLast ? state_dim / 2 - 1 : -1),
      max_error_(p.max_test_error),
      blowup_(p.blowup) {
  if (p.n_eval < 4) throw UserError(fmt::format("n_eval must be >= 4, got {}", p.n_eval));
}

}  // namespace nlinkrl
