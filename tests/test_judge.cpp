// The per-test rule of paper 2.3 (TestJudge) on hand-made state trajectories: the criterion
// decides what the error is taken over, the blow-up check always looks at the full state.
#include <cmath>
#include <limits>
#include <vector>

#include <catch2/catch.hpp>

#include "nlinkrl/eval/test_error.hpp"
#include "nlinkrl/eval/test_judge.hpp"

using namespace nlinkrl;

namespace {

// 1 link: state [x, phi1, xdot, phi1dot]. n_eval = 8, so the tail is steps 6, 7, 8
// ((3*8 + 3) / 4 = 6, the first i >= 6).
EvalProtocol protocol(TestError criterion) {
  EvalProtocol p;
  p.n_eval = 8;
  p.max_test_error = 0.2;
  p.blowup = 100.0;
  p.test_error = criterion;
  return p;
}

using Row = std::vector<double>;

// Feeds one state per step to a judge; returns the 1-based step at which the test failed
// (0: it did not).
int run(const TestJudge& judge, const std::vector<Row>& steps, TestRecord& t) {
  int failed_at = 0;
  Eigen::MatrixXd s(1, 4);
  for (size_t i = 0; i < steps.size(); ++i) {
    for (int c = 0; c < 4; ++c) s(0, c) = steps[i][c];
    if (judge.judge(s, 0, t)) {
      CHECK(failed_at == 0);  // a test fails once
      failed_at = static_cast<int>(i) + 1;
    }
  }
  return failed_at;
}

}  // namespace

TEST_CASE("test_error names: positions, state and cart-and-last, anything else a one-line error", "[eval][judge]") {
  CHECK(parse_test_error("positions", "--test-error") == TestError::kPositions);
  CHECK(parse_test_error("state", "--test-error") == TestError::kState);
  CHECK(parse_test_error("cart-and-last", "--test-error") == TestError::kCartAndLast);
  CHECK(std::string(test_error_name(TestError::kCartAndLast)) == "cart-and-last");
  CHECK(std::string(test_error_name(TestError::kPositions)) == "positions");
  CHECK(std::string(test_error_name(TestError::kState)) == "state");
  CHECK(EvalProtocol{}.test_error == TestError::kPositions);  // the paper's criterion is the default
  try {
    parse_test_error("Positions", "eval.test_error");
    FAIL("no error for 'Positions'");
  } catch (const UserError& e) {
    CHECK(std::string(e.what()) == "eval.test_error must be positions, state or cart-and-last, got 'Positions'");
  }
}

TEST_CASE("settled positions with chattering velocities pass under positions, fail under state",
          "[eval][judge]") {
  // Steps 1-5 (before the tail): a large transient, |phi1| = 0.3 > chi_test, which neither
  // criterion counts. Steps 6-8: |x| = 0.01, |phi1| = 0.05, xdot = +-0.5 (amplitude above
  // chi_test = 0.2), phi1dot = -+0.3.
  std::vector<Row> traj;
  for (int i = 1; i <= 5; ++i) traj.push_back({0.1, 0.3, 1.0, -1.0});
  for (int i = 6; i <= 8; ++i) {
    const double sign = i % 2 == 0 ? 1.0 : -1.0;
    traj.push_back({0.01, i == 7 ? -0.05 : 0.04, 0.5 * sign, -0.3 * sign});
  }

  const TestJudge positions(protocol(TestError::kPositions), 4);
  TestRecord p;
  CHECK(run(positions, traj, p) == 0);
  CHECK(p.steps == 8);
  CHECK(p.error == 0.05);  // max over steps 6-8 of max(|x|, |phi1|): |phi1| at step 7
  CHECK_FALSE(p.failed);
  CHECK(positions.finished(p));
  CHECK(positions.passed(p));

  const TestJudge state(protocol(TestError::kState), 4);
  TestRecord s;
  CHECK(run(state, traj, s) == 6);  // the first tail step, |xdot| = 0.5 >= 0.2
  CHECK(s.failed);
  CHECK_FALSE(s.blew_up);
  CHECK(s.error == 0.5);
  CHECK_FALSE(state.passed(s));

  // Guard: the same trajectory one step short has not finished, so nothing passed early.
  traj.pop_back();
  TestRecord short_run;
  CHECK(run(positions, traj, short_run) == 0);
  CHECK_FALSE(positions.finished(short_run));
  CHECK_FALSE(positions.passed(short_run));
}

TEST_CASE("cart-and-last takes the error over x and the last link only (the authors' code)", "[eval][judge]") {
  // 2 links: state [x, phi1, phi2, xdot, phi1dot, phi2dot]. In the tail |phi1| = 0.3 is above
  // chi_test = 0.2 while |x| <= 0.05 and |phi2| <= 0.15 stay below it.
  const auto judge_all = [](TestError criterion, double x, double phi1, double phi2) {
    const TestJudge judge(protocol(criterion), 6);
    TestRecord t;
    Eigen::MatrixXd s(1, 6);
    for (int i = 1; i <= 8; ++i) {
      s << (i == 7 ? -x : x), phi1, (i == 8 ? -phi2 : 0.5 * phi2), 0.4, -0.4, 0.4;
      judge.judge(s, 0, t);
    }
    return t;
  };
  const TestRecord last = judge_all(TestError::kCartAndLast, 0.05, 0.3, 0.15);
  CHECK(last.error == 0.15);  // max(|x|, |phi2|) over steps 6-8: |phi2| at step 8
  CHECK_FALSE(last.failed);
  const TestRecord positions = judge_all(TestError::kPositions, 0.05, 0.3, 0.15);
  CHECK(positions.failed);  // |phi1| counts there
  CHECK(positions.error == 0.3);
  // Guard: the cart alone can fail it, and so can the last link.
  CHECK(judge_all(TestError::kCartAndLast, 0.25, 0.0, 0.0).failed);
  CHECK(judge_all(TestError::kCartAndLast, 0.0, 0.0, 0.25).failed);
}

TEST_CASE("the error must stay below chi_test, and the blow-up bound itself is not a blow-up", "[eval][judge]") {
  for (TestError c : {TestError::kPositions, TestError::kState}) {
    INFO(test_error_name(c));
    const TestJudge judge(protocol(c), 4);
    std::vector<Row> at_chi(8, Row{0.0, 0.0, 0.0, 0.0});
    at_chi[6] = {0.0, 0.2, 0.0, 0.0};  // step 7: |phi1| = chi_test exactly
    TestRecord t;
    CHECK(run(judge, at_chi, t) == 7);
    CHECK(t.error == 0.2);

    std::vector<Row> at_bound(8, Row{0.0, 0.0, 0.0, 0.0});
    at_bound[1] = {0.0, 0.0, 100.0, -100.0};  // step 2 (not in the tail): |s| = 100, not above
    TestRecord b;
    CHECK(run(judge, at_bound, b) == 0);
    CHECK_FALSE(b.blew_up);
    CHECK(judge.passed(b));
  }
}

TEST_CASE("diverging or non-finite velocities blow up under both criteria while positions stay small",
          "[eval][judge]") {
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (TestError c : {TestError::kPositions, TestError::kState}) {
    INFO(test_error_name(c));
    const TestJudge judge(protocol(c), 4);
    {  // phi1dot = 10^step: above 100 at step 3, before the tail
      std::vector<Row> traj;
      for (int i = 1; i <= 8; ++i) traj.push_back({0.01, -0.02, 0.0, std::pow(10.0, i)});
      TestRecord t;
      CHECK(run(judge, traj, t) == 3);
      CHECK(t.blew_up);
      CHECK(t.failed);
      CHECK(t.error == inf);
      CHECK(t.steps == 3);  // not judged after the blow-up
      CHECK_FALSE(judge.passed(t));
    }
    for (double bad : {nan, inf, -inf}) {  // xdot non-finite at step 7
      INFO("xdot = " << bad);
      std::vector<Row> traj(8, Row{0.01, 0.01, 0.01, 0.01});
      traj[6][2] = bad;
      TestRecord t;
      CHECK(run(judge, traj, t) == 7);
      CHECK(t.blew_up);
      CHECK(t.error == inf);
    }
    {  // a test that already failed on its error and then blows up fails once
      std::vector<Row> traj(8, Row{0.0, 0.0, 0.0, 0.0});
      traj[5] = {0.0, 0.5, 0.0, 0.0};   // step 6: error 0.5 >= 0.2, failed
      traj[6] = {0.0, 0.0, 0.0, 1e3};   // step 7: blow-up
      TestRecord t;
      CHECK(run(judge, traj, t) == 6);  // run() checks no second failure is reported
      CHECK(t.blew_up);
      CHECK(t.error == inf);
    }
  }
}

TEST_CASE("the judge wants a last quarter: n_eval >= 4", "[eval][judge][errors]") {
  EvalProtocol p = protocol(TestError::kPositions);
  p.n_eval = 3;
  CHECK_THROWS_WITH(TestJudge(p, 4), "n_eval must be >= 4, got 3");
}
