// run.attempts: a training that spends its budget without passing starts over from a fresh
// seed. Each attempt must be the ordinary training of its seed, the run's totals the sum of
// its attempts, and a stopped run must resume into the result of an uninterrupted one.
#include <filesystem>
#include <fstream>
#include <set>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "nlinkrl/train/attempts.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "nlinkrl/util/read_file.hpp"
#include "nlinkrl/util/threads.hpp"
#include "progress_rows.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;
namespace fs = std::filesystem;

namespace {

std::string attempts_fresh_dir(const std::string& name) { return test::fresh_dir("attempts", name, false); }

// 1 link, 4 rollouts of 1 280 steps: far too few to pass, so every attempt spends its budget.
TrainConfig attempts_failing_config(int attempts) {
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 3;
  c.max_steps = 5120;
  c.checkpoint_every = 2;
  c.eval.reeval_sets = 1;
  c.attempts = attempts;
  return c;
}

TrainSummary attempt_summary_of(const std::string& dir) {
  return TrainSummary::from_json(nlohmann::json::parse(read_file(dir + "/summary.json")), dir);
}

}  // namespace

TEST_CASE("attempt seeds: the first is the run's seed, the others distinct from every seed's", "[attempts]") {
  std::set<std::uint64_t> seen;
  std::size_t n = 0;
  for (std::uint64_t seed = 0; seed < 2000; ++seed) {
    CHECK(attempt_seed(seed, 1) == seed);
    for (int a = 2; a <= 10; ++a, ++n) {
      const auto s = attempt_seed(seed, a);
      seen.insert(s);
      if (s < 2000) FAIL("attempt " << a << " of seed " << seed << " is the plain seed " << s);
    }
  }
  CHECK(seen.size() == n);
}

TEST_CASE("run.attempts: each failed training starts over from a fresh seed, totals and policy are the run's",
          "[attempts][train]") {
  use_threads(1);
  const std::string dir = attempts_fresh_dir("three");
  const TrainConfig c = attempts_failing_config(3);
  const TrainSummary run = train(c, dir, false, {true});

  REQUIRE(run.attempts.size() == 3);
  long timesteps = 0;
  int evaluations = 0;
  for (int a = 1; a <= 3; ++a) {
    INFO("attempt " << a);
    const std::string ad = attempt_dir(dir, a);
    const TrainSummary one = attempt_summary_of(ad);  // read apart from the run's summary
    REQUIRE_FALSE(one.success);               // the case tests restarts only if none passes
    CHECK(one.seed == attempt_seed(c.seed, a));
    CHECK(run.attempts[a - 1].seed == one.seed);
    CHECK(run.attempts[a - 1].timesteps == one.timesteps);
    CHECK(TrainConfig::from_toml_file(ad + "/config.toml").seed == one.seed);
    CHECK(TrainConfig::from_toml_file(ad + "/config.toml").attempts == 1);
    timesteps += one.timesteps;
    evaluations += one.evaluations;
  }
  CHECK(timesteps == 3 * 5120);
  CHECK(run.timesteps == timesteps);
  CHECK(run.evaluations == evaluations);
  CHECK_FALSE(run.success);
  CHECK(run.seed == c.seed);
  CHECK(read_file(dir + "/policy.pt") == read_file(attempt_dir(dir, 3) + "/policy.pt"));
  CHECK(TrainConfig::from_toml_file(dir + "/config.toml").attempts == 3);

  // What the run wrote is what it returned, and reads back whole.
  const TrainSummary back = attempt_summary_of(dir);
  CHECK(back.to_json() == run.to_json());
  CHECK(back.attempts.size() == 3);

  // Attempt 2 is nothing but the plain training of its seed.
  TrainConfig plain = c;
  plain.attempts = 1;
  plain.seed = attempt_seed(c.seed, 2);
  const std::string plain_dir = attempts_fresh_dir("plain-of-2");
  train(plain, plain_dir, false, {true});
  CHECK(read_file(plain_dir + "/policy.pt") == read_file(attempt_dir(dir, 2) + "/policy.pt"));
  const auto a = test::progress_cells(plain_dir), b = test::progress_cells(attempt_dir(dir, 2));
  REQUIRE(a.size() == 1 + 4);  // header + 4 rollouts
  CHECK(a == b);
}

TEST_CASE("run.attempts: a run that passes at once is the single training of its seed", "[attempts][train][learning]") {
  use_threads(1);
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 1;  // passes the 1-link evaluation (test_train.cpp)
  c.eval.reeval_sets = 0;
  const std::string plain_dir = attempts_fresh_dir("pass-plain"), dir = attempts_fresh_dir("pass-attempts");
  const TrainSummary plain = train(c, plain_dir, false, {true});
  REQUIRE(plain.success);
  c.attempts = 3;
  const TrainSummary run = train(c, dir, false, {true});
  CHECK(run.success);
  CHECK(run.timesteps == plain.timesteps);
  REQUIRE(run.attempts.size() == 1);
  CHECK_FALSE(fs::exists(attempt_dir(dir, 2)));
  CHECK(read_file(dir + "/policy.pt") == read_file(plain_dir + "/policy.pt"));
  CHECK_THROWS_WITH(train(c, dir, true, {true}), Catch::Contains("already succeeded"));
}

TEST_CASE("run.attempts: a run stopped in any attempt resumes into the uninterrupted run's result",
          "[attempts][train][resume]") {
  use_threads(1);
  const TrainConfig c = attempts_failing_config(2);
  const std::string straight = attempts_fresh_dir("straight");
  const TrainSummary want = train(c, straight, false, {true});
  const std::string want_policy = read_file(straight + "/policy.pt");
  REQUIRE(want.attempts.size() == 2);

  const auto stopped_run = [&](const std::string& name) {
    const std::string dir = attempts_fresh_dir(name);
    train(c, dir, false, {true});
    fs::remove(dir + "/summary.json");
    fs::remove(dir + "/policy.pt");
    return dir;
  };
  SECTION("stopped in attempt 2, after its checkpoint at 2 560 steps") {
    const std::string dir = stopped_run("mid-attempt");
    const std::string a2 = attempt_dir(dir, 2);
    fs::remove(a2 + "/summary.json");
    fs::remove(a2 + "/policy.pt");
    REQUIRE(fs::remove(a2 + "/checkpoints/resume_0000005120.json"));  // its last checkpoint, at the budget
    fs::remove(a2 + "/checkpoints/policy_0000005120.pt");
    REQUIRE(fs::exists(a2 + "/checkpoints/resume_0000002560.json"));
    const TrainSummary got = train(c, dir, true, {true});
    CHECK(got.timesteps == want.timesteps);
    CHECK(read_file(dir + "/policy.pt") == want_policy);
    CHECK(test::progress_cells(a2) == test::progress_cells(attempt_dir(straight, 2)));
  }
  SECTION("stopped between attempts") {
    const std::string dir = stopped_run("between");
    fs::remove_all(attempt_dir(dir, 2));
    // Attempt 1 finished: it is read back, not run again (its wall time, marked, is counted).
    auto first = nlohmann::json::parse(read_file(attempt_dir(dir, 1) + "/summary.json"));
    first["wall_s"] = 1000.0;
    std::ofstream(attempt_dir(dir, 1) + "/summary.json") << first.dump();
    const TrainSummary got = train(c, dir, true, {true});
    CHECK(got.attempts.at(0).wall_s == 1000.0);
    CHECK(got.wall_s > 1000.0);
    CHECK(got.timesteps == want.timesteps);
    CHECK(read_file(dir + "/policy.pt") == want_policy);
  }
  SECTION("a damaged summary of a finished attempt is named") {
    const std::string dir = stopped_run("damaged");
    std::ofstream(attempt_dir(dir, 1) + "/summary.json") << "{\"success\": false}\n";
    CHECK_THROWS_WITH(train(c, dir, true, {true}),
                      Catch::Contains("attempt_1/summary.json is damaged") && Catch::Contains("timesteps"));
  }
}

TEST_CASE("run.attempts is checked", "[attempts][config]") {
  TrainConfig c = TrainConfig::defaults(1);
  c.attempts = 0;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("run.attempts must be in 1..100, got 0"));
  c.attempts = 101;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("run.attempts must be in 1..100, got 101"));
  CHECK_THROWS_WITH(TrainConfig::from_toml_string("[run]\nattempts = 1.5\n", "t.toml"), Catch::Contains("attempts"));
}

TEST_CASE("run.attempt_patience: a training stops after that many failed evaluations, unchanged before",
          "[attempts][train]") {
  use_threads(1);
  // Every rollout is evaluated (lambda_r below any reward) and fails: the network is untrained.
  TrainConfig c = attempts_failing_config(1);
  c.max_steps = 8 * 1280;
  c.eval.trigger = EvalTrigger::kEvery;
  c.eval.reward_threshold = -1;
  const std::string full = attempts_fresh_dir("patience-full");
  const TrainSummary spent = train(c, full, false, {true});
  REQUIRE(spent.evaluations == 8);  // the case is what it claims: an evaluation per rollout
  REQUIRE_FALSE(spent.success);

  c.attempt_patience = 3;
  const std::string cut = attempts_fresh_dir("patience-cut");
  const TrainSummary stopped = train(c, cut, false, {true});
  CHECK_FALSE(stopped.success);
  CHECK(stopped.evaluations == 3);
  CHECK(stopped.timesteps == 3 * 1280);
  // The rows before the cut are the full training's: the schedules still follow the budget.
  const auto a = test::progress_cells(full), b = test::progress_cells(cut);
  REQUIRE(b.size() == 1 + 3);
  for (size_t i = 0; i < b.size(); ++i) CHECK(a[i] == b[i]);
  // A resume of the stopped training trains no further.
  CHECK(train(c, cut, true, {true}).timesteps == 3 * 1280);

  // With run.attempts the next attempt starts after the cut.
  c.attempts = 2;
  const std::string two = attempts_fresh_dir("patience-two");
  const TrainSummary run = train(c, two, false, {true});
  REQUIRE(run.attempts.size() == 2);
  CHECK(run.attempts[0].timesteps == 3 * 1280);
  CHECK(run.attempts[1].evaluations == 3);
}
