// Stability zones: the batched zone loop gives exactly the per-test results of evaluate_from,
// an uncontrolled pendulum has an empty zone, and bad input is a one-line UserError.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"

#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/eval/lqr.hpp"
#include "linear_controller.hpp"
#include "nlinkrl/eval/stability_zone.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/util/error.hpp"

using namespace nlinkrl;

namespace {

class ZeroController : public Controller {
 public:
  void forces(const Eigen::MatrixXd& states, Eigen::VectorXd& f) override { f = Eigen::VectorXd::Zero(states.rows()); }
};

ZoneSpec small_spec(const PendulumModel& model, const std::string& a, double ha, const std::string& b, double hb,
                    int nx, int ny, int tests) {
  ZoneSpec s;
  s.axis[0] = {a, state_index(model, a), -ha, ha, nx};
  s.axis[1] = {b, state_index(model, b), -hb, hb, ny};
  s.tests_per_cell = tests;
  s.seed = 7;
  s.protocol = EvalProtocol::of(model);
  s.batch = 5;  // tiny: slots are refilled and the batch is compacted many times
  return s;
}

bool one_line(const std::exception& e) { return std::string(e.what()).find('\n') == std::string::npos; }

}  // namespace

TEST_CASE("zone cell counts equal a direct evaluate_from on the same initial states", "[zone]") {
  use_threads(1);
  SECTION("double-precision LQR controller, 1 link, two threads, both test-error criteria") {
    const PendulumModel model(ModelOptions{});
    const LqrDesign d = design_lqr(model);
    LinearController c0(d.K, model.task().force_max), c1(d.K, model.task().force_max);
    std::vector<int> passed_by[2];
    for (TestError criterion : {TestError::kPositions, TestError::kState}) {
      INFO(test_error_name(criterion));
      ZoneSpec spec = small_spec(model, "phi1", 0.9, "phi1dot", 3.0, 3, 3, 6);
      spec.protocol.test_error = criterion;
      const ZoneResult r = run_zone(model, spec, {&c0, &c1});
      int total = 0, some_fail = 0;
      for (int iy = 0; iy < 3; ++iy)
        for (int ix = 0; ix < 3; ++ix) {
          LinearController direct(d.K, model.task().force_max);
          const EvalResult e = evaluate_from(model, direct, spec.protocol, zone_cell_states(model, spec, ix, iy));
          CHECK(e.tests == spec.tests_per_cell);
          CHECK(r.passed[iy * 3 + ix] == e.passed);
          total += e.passed;
          some_fail += e.passed < e.tests;
        }
      CHECK(total > 0);      // the grid reaches into the zone ...
      CHECK(some_fail > 0);  // ... and out of it, so the comparison means something
      CHECK(r.test_steps > 0);
      passed_by[criterion == TestError::kState] = r.passed;
    }
    // The full state's norm bounds the positions': no cell passes more tests under "state".
    for (int c = 0; c < 9; ++c) CHECK(passed_by[1][c] <= passed_by[0][c]);
  }
  SECTION("shipped TorchScript PPO policy, 1 link") {
    ScriptPolicy p = load_script_policy(std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt");
    const PendulumModel model = model_from_meta(p.meta);
    TorchScriptController c0(p.module), c1(p.module.clone());
    const ZoneSpec spec = small_spec(model, "phi1", 0.6, "phi1dot", 2.0, 2, 2, 5);
    const ZoneResult r = run_zone(model, spec, {&c0, &c1});
    int total = 0;
    for (int iy = 0; iy < 2; ++iy)
      for (int ix = 0; ix < 2; ++ix) {
        TorchScriptController direct(p.module);
        const EvalResult e = evaluate_from(model, direct, spec.protocol, zone_cell_states(model, spec, ix, iy));
        CHECK(r.passed[iy * 2 + ix] == e.passed);
        total += e.passed;
      }
    CHECK(total > 0);
  }
}

TEST_CASE("zone cell states lie in the cell and within x_init elsewhere", "[zone]") {
  const PendulumModel model(ModelOptions{2});
  const ZoneSpec spec = small_spec(model, "phi1", 0.3, "phi2", 0.5, 4, 5, 50);
  const Eigen::MatrixXd s = zone_cell_states(model, spec, 1, 3);
  CHECK(s.rows() == 50);
  CHECK(s.col(1).minCoeff() >= -0.15);
  CHECK(s.col(1).maxCoeff() <= 0.0);
  CHECK(s.col(2).minCoeff() >= 0.1);
  CHECK(s.col(2).maxCoeff() <= 0.3);
  for (int c : {0, 3, 4, 5}) CHECK(s.col(c).cwiseAbs().maxCoeff() <= spec.protocol.x_init);
  CHECK(s == zone_cell_states(model, spec, 1, 3));   // reproducible
  CHECK(s != zone_cell_states(model, spec, 2, 3));
}

TEST_CASE("a controller that always outputs 0 has an empty zone", "[zone]") {
  const PendulumModel model(ModelOptions{});
  ZeroController z0, z1;
  ZoneSpec spec = small_spec(model, "phi1", 0.4, "phi1dot", 1.5, 3, 3, 4);
  spec.batch = 64;
  const ZoneResult r = run_zone(model, spec, {&z0, &z1});
  for (int v : r.passed) CHECK(v == 0);
  CHECK(zone_area(spec, r) == 0.0);
}

TEST_CASE("zone input errors are one-line UserErrors", "[zone][errors]") {
  const PendulumModel model(ModelOptions{});
  try {
    state_index(model, "phi2");
    FAIL("no error for phi2 on a 1-link system");
  } catch (const UserError& e) {
    CHECK(one_line(e));
    CHECK(std::string(e.what()).find("phi2") != std::string::npos);
  }
  ZoneSpec spec = small_spec(model, "phi1", 0.4, "phi1dot", 1.5, 2, 2, 2);
  spec.axis[1].lo = spec.axis[1].hi = 0.5;
  try {
    validate_zone(model, spec);
    FAIL("no error for an empty range");
  } catch (const UserError& e) {
    CHECK(one_line(e));
    CHECK(std::string(e.what()).find("phi1dot") != std::string::npos);
  }
  ScriptPolicy p = load_script_policy(std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt");
  try {
    require_links(p, 2);
    FAIL("no error for a 1-link policy on a 2-link system");
  } catch (const UserError& e) {
    CHECK(one_line(e));
  }
}

TEST_CASE("nlinkrl zone rejects bad input with one line and exit code 2", "[zone][errors][cli]") {
  const std::string policy = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";
  const std::string out = "/tmp/nlinkrl-test-zone-" + std::to_string(::getpid());
  for (const char* args :
       {"--axes phi1,bogus", "--axes phi1", "--range phi1=0.4:-0.4", "--range phi1=0.1:0.1", "--range nope=0:1",
        "--grid 0x3", "--grid 4y4"}) {
    const std::string cmd = std::string(NLINKRL_BINARY) + " zone " + policy + " " + args + " --out " + out +
                            " --no-plot 2>&1";
    FILE* f = popen(cmd.c_str(), "r");
    REQUIRE(f != nullptr);
    std::string text;
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
    const int status = pclose(f);
    INFO(args << ": " << text);
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 2);
    CHECK(std::count(text.begin(), text.end(), '\n') == 1);
  }
  std::system(("rm -rf " + out).c_str());
}
