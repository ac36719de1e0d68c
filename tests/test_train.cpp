// Whole trainings: learning is checked by its outcome (the evaluation protocol passes) and
// a stopped-and-resumed run must equal an uninterrupted one.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <catch2/catch.hpp>

#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/util/threads.hpp"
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
  CHECK(sa->timesteps == 8960);
  CHECK(sa->params == sb->params);
  CHECK(sa->adam_v == sb->adam_v);
  CHECK(sa->env_states == sb->env_states);
  // A third run with another seed differs (the comparison above can fail).
  c.seed = 4;
  const std::string other = fresh_dir("other");
  train(c, other, false, {true});
  CHECK(CheckpointManager(other, 3).latest()->params != sb->params);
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
  const auto loaded = load_policy(dir + "/policy.pt");
  TorchScriptController controller(loaded.module);
  const PendulumModel model = model_from_meta(loaded.meta);
  const EvalResult r = evaluate(model, controller, EvalProtocol::from_task(model.task()), 4242);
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
