// The per-test rule of paper 2.3, in one place for evaluate_from() and the zone loop:
// after each step a test fails at once when its full state [q, qdot] is non-finite or its
// ||.||_inf exceeds the blow-up bound; otherwise, from step i >= 3/4 n_eval on, its error is
// the running max of the criterion's norm (positions q, or the full state: TestError), and
// it fails when that error reaches chi_test (the max only grows, so a failure is final).
// A test passes when it has run n_eval steps without failing.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "nlinkrl/eval/evaluator.hpp"

namespace nlinkrl {

// One test's verdict so far.
struct TestRecord {
  int steps = 0;         // steps judged
  double error = 0;      // max of the criterion's norm over the judged tail steps; +inf: blew up
  bool failed = false;   // blew up, or error >= chi_test
  bool blew_up = false;
};

class TestJudge {
 public:
  // UserError unless n_eval >= 4 (a last quarter needs steps).
  TestJudge(const EvalProtocol& protocol, int state_dim);

  // Judges row `row` of `states` (one row per test) after the test's next step. Returns
  // true when the test fails at this step. A blown-up test is not judged again.
  bool judge(const Eigen::MatrixXd& states, int row, TestRecord& t) const;
  bool finished(const TestRecord& t) const { return t.failed || t.steps >= n_eval_; }
  bool passed(const TestRecord& t) const { return !t.failed && t.steps >= n_eval_; }

 private:
  int n_eval_, tail_start_, dim_, judged_;  // judged_: the criterion's columns, a prefix
  int last_link_ = -1;  // cart-and-last: the column of phi_N (judged_ is then 1, the cart)
  double max_error_, blowup_;
};

// Inline: it runs once per test and step in the zone's hot loop.
inline bool TestJudge::judge(const Eigen::MatrixXd& s, int k, TestRecord& t) const {
  if (t.blew_up) return false;
  const int step = ++t.steps;
  double full = 0, judged = 0;
  bool finite = true;
  for (int i = 0; i < dim_; ++i) {
    const double v = std::abs(s(k, i));
    finite = finite && std::isfinite(v);
    full = std::max(full, v);
    if (i + 1 == judged_) judged = full;  // state order [q, qdot]: positions come first
  }
  if (!finite || full > blowup_) {
    const bool now = !t.failed;
    t.failed = t.blew_up = true;
    t.error = std::numeric_limits<double>::infinity();
    return now;
  }
  if (step < tail_start_) return false;
  if (last_link_ > 0) judged = std::max(judged, std::abs(s(k, last_link_)));
  t.error = std::max(t.error, judged);
  if (t.failed || t.error < max_error_) return false;
  t.failed = true;
  return true;
}

}  // namespace nlinkrl
