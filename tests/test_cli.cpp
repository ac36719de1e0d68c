// The nlinkrl executable as a user runs it: output format and exit codes.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>
#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <utility>
#include <sys/wait.h>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include <nlohmann/json.hpp>

#include "nlinkrl/io/policy_file.hpp"
#include "cli_run.hpp"
#include "temp_dir.hpp"

namespace {

using Result = nlinkrl::test::CliResult;
Result run(const std::string& args) { return nlinkrl::test::run_cli(args); }
int lines(const std::string& s) { return nlinkrl::test::count_lines(s); }
using nlinkrl::test::read_text;

const char* kNoCriterionNote = "policy has no recorded test_error; using the paper's 'positions'";

}  // namespace

TEST_CASE("simulate prints the trajectory as CSV", "[cli][simulate]") {
  const auto r = run("simulate --links 2 --state=0,0.05,0,0,0,0 --steps 10");
  REQUIRE(r.code == 0);
  CHECK(r.out.rfind("t,x,phi1,phi2,xdot,phi1dot,phi2dot\n0,0,0.05,0,0,0,0\n", 0) == 0);
  CHECK(lines(r.out) == 12);  // header, t = 0, 10 steps
  CHECK(r.out.find("\n0.2,") != std::string::npos);  // last row at t = 10 * 0.02 s
}

TEST_CASE("simulate follows a force file", "[cli][simulate]") {
  const std::string path = "/tmp/nlinkrl-test-forces-" + std::to_string(::getpid()) + ".csv";
  std::ofstream(path) << "1.0\n1.0\n-2.5\n";
  const auto r = run("simulate --force-csv " + path);
  CHECK(r.code == 0);
  CHECK(lines(r.out) == 5);  // steps default to the file's length
  const auto push = run("simulate --force 1 --steps 2"), pull = run("simulate --force -1 --steps 2");
  CHECK(push.out != pull.out);
  CHECK(run("simulate --force-csv " + path + " --steps 10").code == 2);  // more steps than forces
  std::remove(path.c_str());
}

TEST_CASE("simulate rejects bad input with one line and exit code 2", "[cli][simulate][errors]") {
  for (const char* args : {"simulate --links 1 --state 0,0,0", "simulate --state=0,abc,0,0",
                                  "simulate --force-csv /nonexistent/forces.csv", "simulate --links 0",
                                  "simulate --steps nope", "simulate --force nan"}) {
    const auto r = run(args);
    INFO(args << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.rfind("nlinkrl: error:", 0) == 0);
  }
}

TEST_CASE("friction law, integrator and time limit flags: validated, recorded, used", "[cli][train][eval][errors]") {
  const std::string dir = "/tmp/nlinkrl-test-variants-" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  const std::string train = "train --links 1 --max-steps 1280 --quiet --out /nonexistent/never ";
  const std::pair<std::string, const char*> bad[] = {
      {train + "--friction 0.01 --friction-law cubic", "--friction-law"},
      {train + "--friction 0.01 --friction-eps 0", "friction smoothing eps must be > 0"},
      {train + "--friction 0.01 --friction-eps nan", "friction smoothing eps must be > 0"},
      {train + "--friction-eps 0.05", "--friction-eps applies only with joint friction"},
      {train + "--integrator euler", "--integrator"},
      {train + "--rho-inf 0.5", "--rho-inf applies only with --integrator generalized-alpha"},
      {train + "--integrator generalized-alpha --rho-inf 1.5", "rho_inf must be in [0, 1]"},
      {train + "--time-limit maybe", "--time-limit"},
      {"simulate --friction 0.01 --friction-law cubic", "--friction-law"},
      {"simulate --friction-law linear", "--friction-law applies only with joint friction"}};
  for (const auto& [args, what] : bad) {
    const auto r = run(args);
    INFO(args << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.rfind("nlinkrl: error:", 0) == 0);
    CHECK(r.out.find(what) != std::string::npos);
  }
  CHECK(lines(run("simulate --integrator generalized-alpha --rho-inf 0.8 --steps 5").out) == 7);

  // A training with every new option: config.toml and the policy carry them to eval.
  const auto t = run("train --links 1 --seed 0 --max-steps 1280 --quiet --out " + dir +
                     " --integrator generalized-alpha --rho-inf 0.8 --time-limit off"
                     " --friction 0.01 --friction-law linear --friction-eps 0.02");
  REQUIRE(t.code == 0);
  std::ifstream in(dir + "/config.toml");
  const std::string config((std::istreambuf_iterator<char>(in)), {});
  for (const char* line : {"integrator = 'generalized-alpha'", "rho_inf = 0.8", "time_limit = false",
                           "friction_law = 'linear'", "friction_eps = 0.02"}) {
    INFO(line);
    CHECK(config.find(line) != std::string::npos);
  }
  const auto e = run("eval " + dir + "/policy.pt --tests 1 --n-eval 50 --json");
  INFO(e.out);
  CHECK(e.code == 0);
  CHECK(e.out.find("f_rel = 0.01 (linear law), generalized-alpha rho_inf = 0.8") != std::string::npos);
  // Flags override the policy's model; one that would be ignored is an error.
  const auto rk4 = run("eval " + dir + "/policy.pt --tests 1 --n-eval 50 --json --integrator rk4");
  CHECK(rk4.code == 0);
  CHECK(rk4.out.find("generalized-alpha") == std::string::npos);
  CHECK(run("eval " + dir + "/policy.pt --tests 1 --integrator rk4 --rho-inf 0.5").code == 2);
  std::filesystem::remove_all(dir);
}

TEST_CASE("every command has --help", "[cli]") {
  for (const char* cmd : {"", "simulate", "train", "eval", "zone", "lqr", "sweep", "sweep merge", "bench",
                          "bench env", "bench ppo"}) {
    const auto r = run(std::string(cmd) + " --help");
    INFO(cmd);
    CHECK(r.code == 0);
    CHECK(r.out.find("Usage") != std::string::npos);
  }
}

TEST_CASE("eval rejects a missing or corrupt policy with one line", "[cli][eval][errors]") {
  const std::string path = "/tmp/nlinkrl-test-corrupt-" + std::to_string(::getpid()) + ".pt";
  std::ofstream(path) << "PK\x03\x04 not really a zip";
  for (const std::string& args : {"eval " + path, std::string("eval /nonexistent/policy.pt")}) {
    const auto r = run(args);
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
  }
  std::remove(path.c_str());
}

TEST_CASE("train rejects curriculum flags the curriculum would ignore", "[cli][train][errors][curriculum]") {
  // Each of these used to train with the flag silently dropped; the error names the flag.
  const std::pair<const char*, const char*> cases[] = {
      {"--cl-factor 0.5", "--cl-factor"},
      {"--cl-decay-steps 7000", "--cl-decay-steps"},
      {"--cl-damping 0.2", "--cl-damping"},
      {"--cl-values 1,0.8 --cl-adaptive --cl-decay-steps 7000", "--cl-decay-steps"},
      {"--cl-values 1,0.8 --cl-adaptive --cl-function linear", "--cl-function"},
      {"--cl-values 1,0.8 --cl-decay-steps 7000 --cl-min-step 0.6", "--cl-min-step"},
      {"--cl-values 1,0.8 --cl-decay-steps 7000 --cl-floor 0.1", "--cl-floor"},
      {"--cl-schedule 1,8@5000 --cl-decay-steps 7000", "--cl-decay-steps"}};
  for (const auto& [flags, name] : cases) {
    const auto r = run(std::string("train --links 1 --max-steps 1280 --quiet --out /nonexistent/never ") + flags);
    INFO(flags << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.rfind("nlinkrl: error:", 0) == 0);
    CHECK(r.out.find(name) != std::string::npos);
  }
}

TEST_CASE("test-error flag and config key take positions or state, anything else is one line, exit 2",
          "[cli][errors][criterion]") {
  const std::string dir = nlinkrl::test::fresh_dir("cli", "criterion-errors", true);
  const std::string policy = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";
  std::ofstream(dir + "/bad.toml") << "[eval]\ntest_error = \"both\"\n";
  const std::pair<std::string, const char*> cases[] = {
      {"train --links 1 --max-steps 1280 --quiet --out /nonexistent/never --test-error both", "--test-error"},
      {"eval " + policy + " --test-error both", "--test-error"},
      {"zone " + policy + " --no-plot --out /nonexistent/never --test-error both", "--test-error"},
      {"lqr --out /nonexistent/never.pt --test-error both", "--test-error"},
      {"train --config " + dir + "/bad.toml --max-steps 1280 --quiet --out /nonexistent/never", "eval.test_error"}};
  for (const auto& [args, name] : cases) {
    const auto r = run(args);
    INFO(args << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out == std::string("nlinkrl: error: ") + name + " must be positions, state or cart-and-last, got 'both'\n");
  }
  // The note about a policy without a recorded criterion comes only after the input checks.
  for (const std::string& args : {"eval " + policy + " --n-eval 2", "eval " + policy + " --tests 3 --required 4",
                                  "zone " + policy + " --no-plot --grid 0x3 --out " + dir + "/zone"}) {
    const auto r = run(args);
    INFO(args << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(lines(r.out) == 1);
    CHECK(r.out.find(kNoCriterionNote) == std::string::npos);
  }
  for (const char* cmd : {"train", "eval", "zone", "lqr"}) {
    INFO(cmd);
    CHECK_THAT(run(std::string(cmd) + " --help").out, Catch::Contains("--test-error"));
  }
}

TEST_CASE("eval and zone judge by the policy's recorded criterion, and --test-error overrides it",
          "[cli][eval][zone][criterion]") {
  using nlinkrl::TestError;
  const std::string dir = nlinkrl::test::fresh_dir("cli", "criterion", true);
  // A copy of models/ppo_3link.pt that records nothing, as files from before the choice; and
  // copies that record each. (On 400 steps its tests have not settled and the rates dominate
  // the full-state norm.)
  nlinkrl::ScriptPolicy p = nlinkrl::load_script_policy(std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_3link.pt");
  p.meta.erase("test_error");
  const std::string none = dir + "/none.pt";
  nlinkrl::save_policy(none, p.module, p.meta);
  REQUIRE_FALSE(nlinkrl::test_error_from_meta(nlinkrl::load_script_policy(none).meta).has_value());
  for (TestError c : {TestError::kState, TestError::kPositions}) {
    nlinkrl::record_test_error(p.meta, c);
    nlinkrl::save_policy(dir + "/" + nlinkrl::test_error_name(c) + ".pt", p.module, p.meta);
  }
  const std::string state = dir + "/state.pt", positions = dir + "/positions.pt";

  // The per-test errors of a short evaluation, from the last line (a note may come first).
  struct Eval {
    std::string test_error, errors;
    bool noted;
  };
  auto eval = [&](const std::string& args) {
    const auto r = run("eval " + args + " --json --tests 6 --n-eval 400");
    INFO(args << " -> " << r.out);
    REQUIRE(r.code == 0);
    const std::string last = r.out.substr(r.out.rfind('\n', r.out.size() - 2) + 1);
    const auto j = nlohmann::json::parse(last);
    return Eval{j.at("test_error").get<std::string>(), j.at("errors").dump(),
                r.out.find(kNoCriterionNote) != std::string::npos};
  };
  const Eval by_state = eval(state), by_positions = eval(positions);
  CHECK(by_state.test_error == "state");
  CHECK(by_positions.test_error == "positions");
  CHECK(by_state.errors != by_positions.errors);  // guard: the two criteria differ on this policy
  CHECK_FALSE(by_state.noted);
  CHECK_FALSE(by_positions.noted);

  const Eval overridden = eval(state + " --test-error positions");
  CHECK(overridden.test_error == "positions");
  CHECK(overridden.errors == by_positions.errors);
  CHECK(eval(positions + " --test-error state").errors == by_state.errors);

  const Eval unrecorded = eval(none);  // the paper's criterion, said on stderr
  CHECK(unrecorded.noted);
  CHECK(unrecorded.errors == by_positions.errors);
  const Eval unrecorded_flag = eval(none + " --test-error state");
  CHECK_FALSE(unrecorded_flag.noted);
  CHECK(unrecorded_flag.errors == by_state.errors);

  // zone: the same choice, recorded in zone.json.
  auto zone = [&](const std::string& args) {
    const auto r = run("zone " + args + " --axes phi1,phi2 --grid 2x2 --tests-per-cell 3 --n-eval 100 --no-plot --threads 1 --out " +
                       dir + "/zone");
    INFO(args << " -> " << r.out);
    REQUIRE(r.code == 0);
    const auto j = nlohmann::json::parse(read_text(dir + "/zone/zone.json"));
    return std::make_pair(j.at("test_error").get<std::string>(), r.out.find(kNoCriterionNote) != std::string::npos);
  };
  CHECK(zone(state) == std::make_pair(std::string("state"), false));
  CHECK(zone(state + " --test-error positions") == std::make_pair(std::string("positions"), false));
  CHECK(zone(none) == std::make_pair(std::string("positions"), true));

  // lqr records the paper's criterion, or the flag's.
  REQUIRE(run("lqr --links 1 --out " + dir + "/lqr.pt").code == 0);
  REQUIRE(run("lqr --links 1 --test-error state --out " + dir + "/lqr_state.pt").code == 0);
  CHECK(nlinkrl::test_error_from_meta(nlinkrl::load_script_policy(dir + "/lqr.pt").meta) == TestError::kPositions);
  CHECK(nlinkrl::test_error_from_meta(nlinkrl::load_script_policy(dir + "/lqr_state.pt").meta) == TestError::kState);
}

// lqr --config: the reference controller for a task row of a config file (the 4-link row of
// docs/robust.md was chosen with it), clamped at that row's force; --links still overrides.
// eval --trace: one test's trajectory. Judged apart from the evaluator: a passing test's e is
// the max of |x|, |phi| over the rows of its last quarter; a blown-up test's trace ends at the
// first row above the blow-up bound (100).
TEST_CASE("eval --trace writes one test's trajectory, from which its verdict can be re-derived", "[cli][eval]") {
  const std::string dir = nlinkrl::test::fresh_dir("cli", "trace", true);
  const std::string policy = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";
  const std::string args = "eval " + policy + " --tests 6 --seed 7 --n-eval 400 --x-init 0.5";
  const auto table = run(args);
  REQUIRE(table.code == 0);
  // The table's rows for tests 1 and 5 (found by running this command): one blew up, one passed.
  REQUIRE_THAT(table.out, Catch::Contains("test   1: e = blew up"));
  const auto at = table.out.find("test   5: e = ");
  REQUIRE(at != std::string::npos);
  const double e5 = std::stod(table.out.substr(at + 14, 12));
  REQUIRE(table.out.substr(at + 14, 40).find("pass") != std::string::npos);

  auto trace_rows = [&](int test) {
    const std::string path = dir + "/test" + std::to_string(test) + ".csv";
    const auto r = run(args + " --trace " + path + " --trace-test " + std::to_string(test));
    REQUIRE(r.code == 0);
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);
    CHECK(line == "t,x,phi1,xdot,phi1dot,force");
    std::vector<std::vector<double>> rows;
    while (std::getline(in, line)) {
      std::vector<double> row;
      std::stringstream cells(line);
      for (std::string c; std::getline(cells, c, ',');) row.push_back(std::stod(c));
      REQUIRE(row.size() == 6);
      rows.push_back(row);
    }
    return rows;
  };
  const auto passed = trace_rows(5);
  REQUIRE(passed.size() == 401);  // the initial state and 400 steps
  CHECK(passed.back()[0] == Approx(400 * 0.02));
  double e = 0;
  for (std::size_t i = 300; i < passed.size(); ++i) e = std::max({e, std::abs(passed[i][1]), std::abs(passed[i][2])});
  CHECK(e == Approx(e5).epsilon(1e-5));

  const auto blew = trace_rows(1);
  REQUIRE(blew.size() >= 2);
  REQUIRE(blew.size() < 401);
  auto full = [](const std::vector<double>& row) {
    return std::max({std::abs(row[1]), std::abs(row[2]), std::abs(row[3]), std::abs(row[4])});
  };
  CHECK(full(blew.back()) > 100);
  CHECK(full(blew[blew.size() - 2]) <= 100);

  const auto bad = run(args + " --trace " + dir + "/x.csv --trace-test 7");
  CHECK(bad.code == 2);
  CHECK_THAT(bad.out, Catch::Contains("--trace-test must be in 1..6 (the number of tests), got 7"));
  CHECK(run(args + " --trace " + dir + "/y.csv").code != 0);  // which test is not guessed
  CHECK_FALSE(std::filesystem::exists(dir + "/y.csv"));
}

TEST_CASE("lqr --config designs for the config's model and task row", "[cli][lqr]") {
  const std::string dir = nlinkrl::test::fresh_dir("cli", "lqr-config", true);
  std::ofstream(dir + "/task.toml") << "[model]\nlinks = 2\n[task]\nforce_max = 30.0\nx_init = 0.01\n";
  REQUIRE(run("lqr --config " + dir + "/task.toml --out " + dir + "/two.pt").code == 0);
  REQUIRE(run("lqr --config " + dir + "/task.toml --links 1 --out " + dir + "/one.pt").code == 0);
  REQUIRE(run("lqr --links 2 --out " + dir + "/plain.pt").code == 0);
  for (const auto& [file, links, force] : {std::tuple{"two.pt", 2, 30.0}, std::tuple{"one.pt", 1, 30.0},
                                           std::tuple{"plain.pt", 2, 40.0}}) {
    INFO(file);
    nlinkrl::ScriptPolicy p = nlinkrl::load_script_policy(dir + "/" + file);
    CHECK(p.meta.at("links") == links);
    CHECK(p.meta.at("task").at("force_max") == force);
    CHECK(p.meta.at("task").at("x_init") == (force == 30.0 ? 0.01 : 0.05));
    // A state far from upright asks for more than force_max: the module gives exactly +-force_max.
    const auto out = p.module.forward({torch::full({1, 2 * links + 2}, 1.0)}).toTensor();
    CHECK(std::abs(out.item<double>()) == force);
  }
  std::ofstream(dir + "/bad.toml") << "[task]\nforce_maxx = 30.0\n";
  const auto bad = run("lqr --config " + dir + "/bad.toml --out " + dir + "/bad.pt");
  CHECK(bad.code == 2);
  CHECK(lines(bad.out) == 1);
  CHECK_THAT(bad.out, Catch::Contains("force_maxx"));
}

TEST_CASE("train --resume of a run from before the choice continues with 'state' and says so",
          "[cli][train][criterion]") {
  const std::string dir = nlinkrl::test::fresh_dir("cli", "criterion-resume", false);
  REQUIRE(run("train --links 1 --max-steps 1280 --quiet --out " + dir).code == 0);
  // Make it look like a run of an older nlinkrl: no eval.test_error in its config.toml.
  std::string config = read_text(dir + "/config.toml");
  const auto at = config.find("\ntest_error = ");
  REQUIRE(at != std::string::npos);
  config.erase(at + 1, config.find('\n', at + 1) - at);
  REQUIRE(config.find("\ntest_error") == std::string::npos);
  std::ofstream(dir + "/config.toml") << config;

  const auto r = run("train --resume " + dir + " --max-steps 2560 --quiet");
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("has no eval.test_error"));
  CHECK(nlohmann::json::parse(read_text(dir + "/summary.json")).at("test_error") == "state");
  CHECK_THAT(read_text(dir + "/config.toml"), Catch::Contains("\ntest_error = 'state'"));
}

TEST_CASE("an unknown command is named, with the nearest one, --version says what was built", "[cli][errors]") {
  const auto typo = run("trian --links 1");
  CHECK(typo.code == 2);
  CHECK(lines(typo.out) == 1);
  CHECK(typo.out.find("unknown command 'trian'; did you mean 'train'?") != std::string::npos);
  const auto far = run("frobnicate");
  CHECK(far.code == 2);
  CHECK(lines(far.out) == 1);
  CHECK(far.out.find("unknown command 'frobnicate'") != std::string::npos);
  CHECK(far.out.find("did you mean") == std::string::npos);  // nothing is near it
  const auto version = run("--version");
  CHECK(version.code == 0);
  CHECK(version.out.rfind("nlinkrl 0.1.0 (commit ", 0) == 0);
  CHECK(version.out.find(" build, ") != std::string::npos);
  CHECK(version.out.find(" ISA, ") != std::string::npos);
  CHECK(version.out.find(" kernels)") != std::string::npos);
  // The kernels' width: forced narrow, or refused in one line when it is no width.
  const auto narrow = nlinkrl::test::run_cli("--version", true, "NLINKRL_KERNELS=sse2");
  CHECK(narrow.code == 0);
  CHECK_THAT(narrow.out, Catch::Contains("sse2 kernels)"));
  const auto bad = nlinkrl::test::run_cli("train --links 1 --max-steps 100", true, "NLINKRL_KERNELS=avx9");
  CHECK(bad.code == 2);
  CHECK(lines(bad.out) == 1);
  CHECK_THAT(bad.out, Catch::Contains("NLINKRL_KERNELS must be sse2, avx2, avx512 or auto, got 'avx9'"));
}
