// run.hard_starts: the initial states of tests that failed an evaluation become training
// starts. What enters the pool must be exactly such states (never a final fresh set's), the
// run must differ from the plain one only after its first failed evaluation, and a resumed run
// must equal an uninterrupted one.
#include <algorithm>
#include <filesystem>
#include <fstream>

#include <catch2/catch.hpp>

#include "nlinkrl/torch/actor_tensors.hpp"
#include "nlinkrl/torch/script_policy.hpp"
#include <nlohmann/json.hpp>

#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/eval/evaluator.hpp"
#include "nlinkrl/io/policy_file.hpp"
#include "nlinkrl/train/eval_seeds.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "nlinkrl/util/read_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "progress_rows.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;
namespace fs = std::filesystem;

namespace {

std::string hard_fresh_dir(const std::string& name) { return test::fresh_dir("hard", name, false); }

// 1 link, an evaluation after every rollout (lambda_r 0): the untrained policy fails tests from
// the first rollout on, so the pool fills at once.
TrainConfig hard_config(double hard_starts) {
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 3;
  c.max_steps = 5120;  // 4 rollouts
  c.checkpoint_every = 2;
  c.eval.trigger = "every";
  c.eval.reward_threshold = 0;
  c.eval.reeval_sets = 2;
  c.hard_starts = hard_starts;
  return c;
}

nlohmann::json last_hard_resume_state(const std::string& dir) {
  std::string last;
  for (const auto& e : fs::directory_iterator(dir + "/checkpoints")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("resume_", 0) == 0 && name > fs::path(last).filename().string()) last = e.path().string();
  }
  REQUIRE_FALSE(last.empty());
  return nlohmann::json::parse(read_file(last));
}

// Is `row` (D values) one of the rows of `states`?
bool is_test_start_row(const std::vector<double>& pool, std::size_t at, int D, const Eigen::MatrixXd& states) {
  for (int t = 0; t < states.rows(); ++t) {
    bool same = true;
    for (int i = 0; i < D && same; ++i) same = pool[at * D + i] == states(t, i);
    if (same) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("run.hard_starts: the pool holds failed tests' starts, never a fresh set's, the run changes after "
          "its first failed evaluation",
          "[hard_starts][train]") {
  use_threads(1);
  const TrainConfig hard = hard_config(1.0), plain = hard_config(0.0);
  const std::string hard_dir = hard_fresh_dir("on"), plain_dir = hard_fresh_dir("off");
  const TrainSummary s = train(hard, hard_dir, false, {true});
  train(plain, plain_dir, false, {true});
  REQUIRE(s.evaluations >= 2);
  REQUIRE_FALSE(s.success);

  const auto state = last_hard_resume_state(hard_dir);
  const auto pool = state.at("hard_starts").at("pool").get<std::vector<double>>();
  const PendulumModel model(hard.model, hard.task);
  const int D = model.state_dim();
  REQUIRE(pool.size() >= static_cast<std::size_t>(D));  // the checks below see something
  REQUIRE(pool.size() % D == 0);
  EvalProtocol protocol = EvalProtocol::of(model);
  for (std::size_t r = 0; r < pool.size() / D; ++r) {
    INFO("pool row " << r);
    bool from_an_evaluation = false;
    for (int i = 0; i < s.evaluations && !from_an_evaluation; ++i)
      from_an_evaluation = is_test_start_row(pool, r, D, test_initial_states(model, protocol, eval_seed(hard.seed, i)));
    CHECK(from_an_evaluation);
    for (int set = 0; set < hard.eval.reeval_sets; ++set)
      CHECK_FALSE(is_test_start_row(pool, r, D, test_initial_states(model, protocol, reeval_seed(hard.seed, set))));
  }
  CHECK_FALSE(last_hard_resume_state(plain_dir).contains("hard_starts"));

  // Rollout 1 (before any evaluation) is the plain run's; with every reset from the pool, the
  // rollouts after it are not.
  const auto a = test::progress_cells(hard_dir), b = test::progress_cells(plain_dir);
  REQUIRE(a.size() == 1 + 4);
  REQUIRE(b.size() == 1 + 4);
  CHECK(a[1] == b[1]);
  CHECK(a[3] != b[3]);
}

TEST_CASE("run.hard_starts: a run stopped and resumed equals an uninterrupted one", "[hard_starts][train][resume]") {
  use_threads(1);
  TrainConfig c = hard_config(0.5);
  const std::string resumed = hard_fresh_dir("resumed"), straight = hard_fresh_dir("straight");
  c.max_steps = 2560;
  train(c, resumed, false, {true});
  c.max_steps = 5120;
  train(c, resumed, true, {true});
  train(c, straight, false, {true});
  CHECK(test::progress_cells(resumed) == test::progress_cells(straight));
  CHECK(read_file(resumed + "/policy.pt") == read_file(straight + "/policy.pt"));
  CHECK(last_hard_resume_state(resumed).at("hard_starts") == last_hard_resume_state(straight).at("hard_starts"));

  // A checkpoint whose pool was lost cannot be resumed as if it had none.
  auto state = last_hard_resume_state(straight);
  state.erase("hard_starts");
  for (const auto& e : fs::directory_iterator(straight + "/checkpoints"))
    if (e.path().filename().string().rfind("resume_", 0) == 0) std::ofstream(e.path()) << state.dump();
  c.max_steps = 6400;
  CHECK_THROWS_WITH(train(c, straight, true, {true}), Catch::Contains("hard_starts"));
}

// 2 links, seed 2, an evaluation after every rollout, half the starts from the pool: the plain
// run stops at rollout 34 with a policy that passes its 50 tests but fails a state of its pool
// (found by running seeds 0-9; the guards below re-check it from the policy file).
TEST_CASE("eval.confirm_hard_starts: a pass stops the run only if it also holds on every pool state",
          "[hard_starts][train][confirm]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(2);
  c.seed = 2;
  c.eval.trigger = "every";
  c.eval.reward_threshold = 0;
  c.eval.reeval_sets = 0;
  c.hard_starts = 0.5;
  const std::string plain_dir = hard_fresh_dir("pool-plain"), dir = hard_fresh_dir("pool-confirmed");
  const TrainSummary plain = train(c, plain_dir, false, {true});
  c.eval.confirm_hard_starts = true;
  const TrainSummary confirmed = train(c, dir, false, {true});

  // Judged apart from the trainer: a policy file on the pool of its run's last checkpoint.
  const auto passes_pool = [](const std::string& run) {
    const auto pool = last_hard_resume_state(run).at("hard_starts").at("pool").get<std::vector<double>>();
    const auto loaded = load_script_policy(run + "/policy.pt");
    TorchScriptController controller(loaded.module);
    const PendulumModel model = model_from_meta(loaded.meta);
    const int D = model.state_dim();
    Eigen::MatrixXd states(static_cast<Eigen::Index>(pool.size()) / D, D);
    for (Eigen::Index r = 0; r < states.rows(); ++r)
      for (int i = 0; i < D; ++i) states(r, i) = pool[r * D + i];
    REQUIRE(states.rows() > 0);
    return evaluate_from(model, controller, EvalProtocol::of(model), states).pass;
  };
  REQUIRE(plain.success);
  REQUIRE_FALSE(passes_pool(plain_dir));  // the case tests something only if the plain pass fails its pool
  REQUIRE(confirmed.success);
  CHECK(passes_pool(dir));

  // The same run up to the rejected pass, which is recorded as a failed evaluation on the pool.
  const auto a = test::progress_cells(plain_dir), b = test::progress_cells(dir);
  REQUIRE(b.size() > a.size());
  CHECK(std::equal(a.begin(), a.end() - 1, b.begin()));
  const auto& rejected = b.at(a.size() - 1);
  CHECK(rejected.at(14) == "0");
  CHECK(rejected.at(12) != "50");  // the pool's size, not the evaluation's 50 tests

  c.hard_starts = 0;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("eval.confirm_hard_starts needs run.hard_starts > 0"));
}

// eval.confirm_x_init: 2 links, seed 1 passes its first evaluation at 61 440 timesteps (the
// case of eval.confirm_sets in test_train.cpp); its policy passes confirmation set 0 drawn from
// the tests' box but not the same set drawn from a box three times as wide (the guards below
// re-check both from the policy file). So only the wide set rejects the pass, and its failed
// starts, not the narrow set's, must enter the pool.
TEST_CASE("eval.confirm_x_init: the confirmation sets draw from their own box, and their failed starts enter the pool",
          "[hard_starts][train][confirm]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(2);
  c.seed = 1;
  c.eval.reeval_sets = 0;
  const std::string plain_dir = hard_fresh_dir("box-plain"), dir = hard_fresh_dir("box-wide");
  const TrainSummary plain = train(c, plain_dir, false, {true});
  REQUIRE(plain.success);
  const int passed_at = plain.evaluations - 1;

  const auto loaded = load_script_policy(plain_dir + "/policy.pt");
  TorchScriptController controller(loaded.module);
  const PendulumModel model = model_from_meta(loaded.meta);
  const EvalProtocol narrow = EvalProtocol::of(model);
  EvalProtocol wide = narrow;
  wide.x_init = 3 * narrow.x_init;
  const std::uint64_t set0 = confirm_seed(c.seed, passed_at, 0);
  REQUIRE(evaluate(model, controller, narrow, set0).pass);
  const Eigen::MatrixXd wide_starts = test_initial_states(model, wide, set0);
  REQUIRE_FALSE(evaluate_from(model, controller, wide, wide_starts).pass);
  CHECK(wide_starts.cwiseAbs().maxCoeff() > narrow.x_init);  // the box is the wide one
  CHECK(wide_starts.cwiseAbs().maxCoeff() <= wide.x_init);

  c.eval.confirm_sets = 1;
  c.eval.confirm_x_init = wide.x_init;
  c.hard_starts = 1e-12;  // a pool is kept, but (practically) never replayed: training is unchanged
  c.max_steps = plain.timesteps;  // end at the pass the wide set rejects
  const TrainSummary widened = train(c, dir, false, {true});
  CHECK_FALSE(widened.success);
  const auto a = test::progress_cells(plain_dir), b = test::progress_cells(dir);
  REQUIRE(a.size() == b.size());
  CHECK(std::equal(a.begin(), a.end() - 1, b.begin()));
  CHECK(b.back().at(14) == "0");  // that rollout's evaluation is recorded as failed

  const auto pool = last_hard_resume_state(dir).at("hard_starts").at("pool").get<std::vector<double>>();
  const int D = model.state_dim();
  bool from_wide_set = false;
  for (std::size_t r = 0; r < pool.size() / D; ++r) from_wide_set = from_wide_set || is_test_start_row(pool, r, D, wide_starts);
  CHECK(from_wide_set);

  c.eval.confirm_x_init = -0.1;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("eval.confirm_x_init must be in 0..10 (0: the task's x_init), got -0.1"));
  c.eval.confirm_x_init = 0.1;
  c.eval.confirm_sets = 0;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("eval.confirm_x_init applies only with eval.confirm_sets > 0"));
}

TEST_CASE("run.hard_starts is checked", "[hard_starts][config]") {
  TrainConfig c = TrainConfig::defaults(1);
  c.hard_starts = 1.5;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("run.hard_starts must be in 0..1, got 1.5"));
  c.hard_starts = -0.1;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("run.hard_starts must be in 0..1"));
}
