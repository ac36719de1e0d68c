// Whole trainings: learning is checked by its outcome (the evaluation protocol passes) and
// a stopped-and-resumed run must equal an uninterrupted one.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <catch2/catch.hpp>

#include "cli_run.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/train/eval_seeds.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "progress_rows.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;
namespace fs = std::filesystem;

namespace {

std::string fresh_dir(const std::string& name) { return test::fresh_dir("train", name, false); }

// progress.csv without the wall-clock columns (wall_s, steps_per_s), a row per string.
std::vector<std::string> deterministic_rows(const std::string& dir) {
  std::vector<std::string> rows;
  for (const auto& cells : test::progress_cells(dir)) {
    std::string joined;
    for (const auto& c : cells) joined += c + ",";
    rows.push_back(joined);
  }
  return rows;
}

TrainConfig small_config() {
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 3;
  c.eval.reeval_sets = 0;
  c.checkpoint_every = 2;
  return c;
}

}  // namespace

TEST_CASE("a run stopped at 4096 steps and resumed to 8192 equals an uninterrupted run", "[train][resume]") {
  use_threads(1);
  const std::string a = fresh_dir("resumed"), b = fresh_dir("straight");
  TrainConfig c = small_config();
  c.max_steps = 4096;
  train(c, a, false, {true});
  c.max_steps = 8192;
  train(c, a, true, {true});
  train(c, b, false, {true});

  const auto ra = deterministic_rows(a), rb = deterministic_rows(b);
  REQUIRE(rb.size() == 1 + 7);  // header + ceil(8192 / 1280) rollouts
  CHECK(ra == rb);
  const auto sa = CheckpointManager(a, 3).latest(), sb = CheckpointManager(b, 3).latest();
  REQUIRE(sa);
  REQUIRE(sb);
  CHECK(sa->counters.timesteps == 8960);
  CHECK(sa->at("learner").at("params") == sb->at("learner").at("params"));
  CHECK(sa->at("learner").at("adam_v") == sb->at("learner").at("adam_v"));
  CHECK(sa->at("collector").at("env_states") == sb->at("collector").at("env_states"));
  // A third run with another seed differs (the comparison above can fail).
  c.seed = 4;
  const std::string other = fresh_dir("other");
  train(c, other, false, {true});
  CHECK(CheckpointManager(other, 3).latest()->at("learner").at("params") != sb->at("learner").at("params"));
}

TEST_CASE("1-link continuous PPO learns to pass the paper's evaluation", "[train][learning]") {
  use_threads(1);
  const std::string dir = fresh_dir("learn1");
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 1;
  c.eval.reeval_sets = 1;
  const auto summary = train(c, dir, false, {true});
  CHECK(summary.success);
  CHECK(summary.timesteps <= 80000);
  // Independently of the trainer: the exported file passes a fresh evaluation.
  const auto loaded = load_script_policy(dir + "/policy.pt");
  TorchScriptController controller(loaded.module);
  const PendulumModel model = model_from_meta(loaded.meta);
  const EvalResult r = evaluate(model, controller, EvalProtocol::of(model), 4242);
  INFO("fresh evaluation passed " << r.passed << "/" << r.tests);
  CHECK(r.passed >= r.tests - 1);
}

TEST_CASE("a run records its test-error criterion in config.toml, summary.json and every policy file",
          "[train][criterion]") {
  use_threads(1);
  for (const TestError criterion : {TestError::kState, TestError::kPositions}) {
    const std::string name = test_error_name(criterion);
    INFO(name);
    const std::string dir = fresh_dir("criterion-" + name);
    TrainConfig c = small_config();
    c.max_steps = 2560;  // two rollouts, a checkpoint after the second
    c.eval.test_error = name;
    const auto summary = train(c, dir, false, {true});
    CHECK(summary.to_json()["test_error"] == name);
    CHECK(TrainConfig::from_toml_file(dir + "/config.toml").test_error() == criterion);
    CHECK(test_error_from_meta(load_policy(dir + "/policy.pt").meta) == criterion);
    int checkpoints = 0;
    for (const auto& e : fs::directory_iterator(dir + "/checkpoints")) {
      if (e.path().extension() != ".pt") continue;
      ++checkpoints;
      CHECK(test_error_from_meta(load_policy(e.path().string()).meta) == criterion);
    }
    CHECK(checkpoints >= 1);  // the loop above checked something
  }
}

// eval.confirm_sets: 2 links, seed 1 passes its first evaluation at 61 440 timesteps with a
// policy that fails a fresh set (found by running seeds 0-1; the guard below re-checks it).
TEST_CASE("eval.confirm_sets: a pass stops the run only if it also passes fresh confirmation sets",
          "[train][confirm]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(2);
  c.seed = 1;
  c.eval.reeval_sets = 0;
  const std::string plain_dir = fresh_dir("confirm-plain");
  const auto plain = train(c, plain_dir, false, {true});
  REQUIRE(plain.success);
  const int k = 3;
  const int i = plain.evaluations - 1;  // the evaluation that passed

  // Judged apart from the trainer: the plain run's policy on the confirmation sets of its
  // passing evaluation. The case only tests something if one of them fails.
  auto passes_sets = [&](const std::string& dir, int evaluation) {
    const auto loaded = load_script_policy(dir + "/policy.pt");
    TorchScriptController controller(loaded.module);
    const PendulumModel model = model_from_meta(loaded.meta);
    const EvalProtocol protocol = EvalProtocol::of(model);
    std::vector<bool> pass{evaluate(model, controller, protocol, eval_seed(c.seed, evaluation)).pass};
    for (int j = 0; j < k; ++j) pass.push_back(evaluate(model, controller, protocol, confirm_seed(c.seed, evaluation, j)).pass);
    return pass;
  };
  const auto plain_sets = passes_sets(plain_dir, i);
  REQUIRE(plain_sets[0]);  // the evaluation the trainer recorded as passed
  REQUIRE(std::count(plain_sets.begin() + 1, plain_sets.end(), false) >= 1);

  c.eval.confirm_sets = k;
  const std::string dir = fresh_dir("confirm-3");
  const auto confirmed = train(c, dir, false, {true});
  // The same training up to the rejected pass: confirmation draws from no training stream.
  const auto a = deterministic_rows(plain_dir), b = deterministic_rows(dir);
  REQUIRE(b.size() > a.size());
  CHECK(std::equal(a.begin(), a.end() - 1, b.begin()));
  const auto cells = test::progress_cells(dir);
  CHECK(cells.at(a.size() - 1).at(14) == "0");  // that rollout's evaluation is recorded as failed
  if (confirmed.success) {
    const auto sets = passes_sets(dir, confirmed.evaluations - 1);
    CHECK(std::count(sets.begin(), sets.end(), true) == k + 1);
  }
  c.eval.confirm_sets = -1;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("eval.confirm_sets must be in 0..100, got -1"));
}

TEST_CASE("the three families of evaluation seeds do not meet", "[train][confirm]") {
  std::set<std::uint64_t> seen;
  std::size_t n = 0;
  for (std::uint64_t seed : {0ULL, 1ULL, 2ULL, 1000ULL}) {
    for (int i = 0; i < 2000; ++i, ++n) seen.insert(eval_seed(seed, i));
    for (int set = 0; set < 100; ++set, ++n) seen.insert(reeval_seed(seed, set));
    for (int i = 0; i < 200; ++i)
      for (int j = 0; j < 5; ++j, ++n) seen.insert(confirm_seed(seed, i, j));
  }
  CHECK(seen.size() == n);
}

TEST_CASE("a run's n_test is its protocol's: summary, policy file and eval's default follow it",
          "[train][config]") {
  use_threads(1);
  TrainConfig c = small_config();
  c.max_steps = 2560;
  c.eval.n_test = 7;
  c.eval.reward_threshold = -1.0;  // every rollout is above lambda_r ...
  c.eval.trigger = "every";        // ... and evaluated, so the summary reports an evaluation
  const std::string dir = fresh_dir("n-test-7");
  const auto summary = train(c, dir, false, {true});
  REQUIRE(summary.evaluations >= 1);
  CHECK(summary.eval_tests == 7);
  const auto meta = load_policy(dir + "/policy.pt").meta;
  CHECK(n_test_from_meta(meta) == 7);
  CHECK(meta.at("task").at("n_learn") == c.n_learn);
  const auto r = test::run_cli("eval " + dir + "/policy.pt --json");
  REQUIRE(r.code == 0);
  CHECK(nlohmann::json::parse(r.out.substr(r.out.find('{'))).at("tests") == 7);
}

// The authors' loop (eval.trigger = "last-step", eval.after_update): every evaluation sees the
// policy that has learnt from the rollout, so the file written at the pass is the one that
// passed, and the last-step rule fires on rollouts the paper's gate would not evaluate.
TEST_CASE("the last-step trigger after the update: the written policy is the one that passed", "[train][trigger]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 2;
  c.eval.reeval_sets = 0;
  c.eval.trigger = "last-step";
  c.eval.after_update = true;
  const std::string dir = fresh_dir("last-step");
  const auto summary = train(c, dir, false, {true});
  REQUIRE(summary.success);
  const auto loaded = load_script_policy(dir + "/policy.pt");
  TorchScriptController controller(loaded.module);
  const PendulumModel model = model_from_meta(loaded.meta);
  CHECK(evaluate(model, controller, EvalProtocol::of(model), eval_seed(c.seed, summary.evaluations - 1)).pass);
  // Rows with an evaluation whose mean reward is at or below lambda_r: the paper's gate and
  // "every" never evaluate there; last-step does when the last step's reward is good.
  int below_mean = 0, evaluated = 0;
  const auto rows = test::progress_cells(dir);
  for (auto cells = rows.begin() + 1; cells != rows.end(); ++cells) {  // after the header
    if (cells->at(14).empty()) continue;
    ++evaluated;
    if (std::stod(cells->at(2)) <= c.eval.reward_threshold) ++below_mean;
  }
  CHECK(evaluated == summary.evaluations);
  CHECK(below_mean >= 1);
}
