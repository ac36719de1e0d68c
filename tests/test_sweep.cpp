// Sweeps: the grid a spec describes, its errors, shards, results.csv durability, and a
// killed sweep re-run to completion (issue 6).
#include <signal.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include <catch2/catch.hpp>
#include <fmt/format.h>

#include "nlinkrl/train/trainer.hpp"
#include "nlinkrl/sweep/results_file.hpp"
#include "nlinkrl/sweep/sweep_runner.hpp"
#include "nlinkrl/sweep/sweep_spec.hpp"
#include "nlinkrl/util/error.hpp"
#include "temp_dir.hpp"

extern char** environ;

using namespace nlinkrl;
namespace fs = std::filesystem;

namespace {

std::string temp_dir(const std::string& name) { return test::fresh_dir("sweep", name, true); }

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The message of the UserError `text` raises, which must be one line.
std::string spec_error(const std::string& text) {
  try {
    SweepSpec::from_string(text, "spec.toml");
  } catch (const UserError& e) {
    const std::string m = e.what();
    CHECK(m.find('\n') == std::string::npos);
    return m;
  }
  FAIL("no error for:\n" << text);
  return "";
}

// Tiny trainings (two short rollouts) so a grid runs in about a second.
const char* kTinySpec = R"(
[sweep]
cases = 2
[fixed.run]
max_steps = 2560
checkpoint_every = 1
[fixed.eval]
reeval_sets = 0
[[axis]]
key = "values"
pattern = "1,n"
n = [0.5, 1]
[[axis]]
key = "decay_steps"
range = { start = 500, stop = 1000, step = 500 }
)";

std::map<long, int> cell_counts(const std::string& results, std::size_t columns) {
  std::map<long, int> counts;
  std::ifstream in(results);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::size_t commas = 0;
    for (char c : line) commas += c == ',';
    REQUIRE(commas + 1 == columns);  // never a torn line
    ++counts[std::stol(line.substr(0, line.find(',')))];
  }
  return counts;
}

}  // namespace

TEST_CASE("a spec's grid: cases innermost, patterns and ranges expanded", "[sweep]") {
  const auto spec = SweepSpec::from_string(kTinySpec, "tiny.toml");
  REQUIRE(spec.size() == 2 * 2 * 2);
  REQUIRE(spec.axis_columns() ==
          std::vector<std::string>{"curriculum.values", "curriculum.values.n", "curriculum.decay_steps", "seed"});
  const auto c0 = spec.cell(0), c1 = spec.cell(1), c7 = spec.cell(7);
  CHECK(c0.labels == std::vector<std::string>{"1 0.5", "0.5", "500", "0"});
  CHECK(c1.labels == std::vector<std::string>{"1 0.5", "0.5", "500", "1"});
  CHECK(c7.labels == std::vector<std::string>{"1 1", "1", "1000", "1"});
  CHECK(c0.config.curriculum.values == "1,0.5");
  CHECK(c7.config.curriculum.values == "1,1");
  CHECK(c7.config.curriculum.decay_steps == 1000);
  CHECK(c7.config.seed == 1);
  CHECK(c7.config.max_steps == 2560);
  CHECK(c7.config.eval.reeval_sets == 0);

  const auto ranges = SweepSpec::from_string(R"(
[[axis]]
key = "factor"
range = { start = 0.001, stop = 0.1, count = 3, log = true }
[[axis]]
key = "model.mass_scale"
range = { start = 1.0, stop = 1.3, step = 0.1 }
[[axis]]
key = "values"
pattern = "1, 4n, n"
n = { start = 2, stop = 4, step = 2 }
[[axis]]
key = "links"
values = [2]
[fixed.curriculum]
decay_steps = 5000
)", "ranges.toml");
  REQUIRE(ranges.size() == 3 * 4 * 2);
  CHECK(ranges.axes()[0].labels == std::vector<std::string>{"0.001", "0.01", "0.1"});
  CHECK(ranges.axes()[1].labels == std::vector<std::string>{"1", "1.1", "1.2", "1.3"});
  CHECK(ranges.axes()[2].labels == std::vector<std::string>{"1 8 2", "1 16 4"});
  CHECK(ranges.cell(0).config.model.links == 2);
  CHECK(ranges.cell(0).config.seed == 0);  // no seed axis: the config's seed
}

TEST_CASE("the four-variant Table 4 spec: time limit and integrator as axes", "[sweep]") {
  const auto spec = SweepSpec::from_file(std::string(NLINKRL_SOURCE_DIR) + "/tools/experiments/history/table4_variants.toml");
  REQUIRE(spec.size() == 3 * 2 * 2 * 30);
  CHECK(spec.axis_columns() == std::vector<std::string>{"model.links", "task.time_limit", "model.integrator", "seed"});
  const auto first = spec.cell(0), last = spec.cell(spec.size() - 1);
  CHECK(first.labels == std::vector<std::string>{"1", "true", "rk4", "0"});
  CHECK(first.config.task.time_limit);
  CHECK(first.config.model.integrator == "rk4");
  CHECK(last.labels == std::vector<std::string>{"3", "false", "generalized-alpha", "29"});
  CHECK_FALSE(last.config.task.time_limit);
  CHECK(last.config.model.integrator == "generalized-alpha");
  CHECK(last.config.model.links == 3);
  CHECK(last.config.rollout_steps() == 2048);  // n_steps stays n_episode,max without a time limit
  // The baseline cell is table4_more_seeds.toml's training exactly.
  const auto more = SweepSpec::from_file(std::string(NLINKRL_SOURCE_DIR) + "/tools/experiments/paper/table4_more_seeds.toml");
  CHECK(spec.cell(30 * 4 + 7).config.to_toml() == more.cell(30 + 7).config.to_toml());  // 2 links, seed 7
}

TEST_CASE("bad specs give one-line errors naming the problem", "[sweep][errors]") {
  CHECK_THAT(spec_error("[sweeps]\ncases = 2\n"), Catch::Contains("unknown key 'sweeps'"));
  CHECK_THAT(spec_error("[sweep]\ncase = 2\n"), Catch::Contains("unknown key [sweep] case"));
  CHECK_THAT(spec_error("[fixed.ppo]\nlr = 1\n"), Catch::Contains("unknown training key 'ppo.lr'"));
  CHECK_THAT(spec_error("[[axis]]\nkey = \"decay\"\nvalues = [1]\n"), Catch::Contains("unknown training key 'decay'"));
  CHECK_THAT(spec_error("[[axis]]\nkey = \"decay_steps\"\nvalues = []\n"), Catch::Contains("empty"));
  CHECK_THAT(spec_error("[[axis]]\nkey = \"decay_steps\"\nrange = { start = 10, stop = 5, step = 1 }\n"),
             Catch::Contains("below start"));
  CHECK_THAT(spec_error("[[axis]]\nkey = \"decay_steps\"\nrange = { start = 1, stop = 5, step = 0 }\n"),
             Catch::Contains("step must be a finite number > 0"));
  CHECK_THAT(spec_error("[[axis]]\nkey = \"decay_steps\"\nrange = { start = 1, stop = 5 }\n"),
             Catch::Contains("exactly one of step or count"));
  // A float count too large for any integer (its conversion was undefined behaviour).
  CHECK_THAT(spec_error("[[axis]]\nkey = \"decay_steps\"\nrange = { start = 1, stop = 5, count = 1e280 }\n"),
             Catch::Contains("range count must be an integer"));
  CHECK_THAT(spec_error("[[axis]]\nkey = \"values\"\npattern = \"1,n\"\n"), Catch::Contains("pattern and n"));
  CHECK_THAT(spec_error("[[axis]]\nkey = \"values\"\npattern = \"1,xn\"\nn = [1]\n"), Catch::Contains("is not a finite number"));
  CHECK_THAT(spec_error("[sweep]\ncases = 2\n[[axis]]\nkey = \"seed\"\nvalues = [1]\n"),
             Catch::Contains("varied twice"));
  CHECK_THAT(spec_error("[fixed.run]\nseed = 1\n[[axis]]\nkey = \"seed\"\nvalues = [1, 2]\n"),
             Catch::Contains("both fixed and varied"));
  CHECK_THAT(spec_error("[[axis]]\nkey = \"links\"\nvalues = [1, 1]\n"), Catch::Contains("appears twice"));
  // A value the training config rejects is caught when the cell is built, before any training.
  const auto spec = SweepSpec::from_string("[[axis]]\nkey = \"values\"\nvalues = [\"1,0.8,3\"]\n[fixed.curriculum]\ndecay_steps = 100\n", "s.toml");
  CHECK_THROWS_AS(spec.cell(0), UserError);
  CHECK_THROWS_AS(parse_shard("0/3"), UserError);
  CHECK_THROWS_AS(parse_shard("4/3"), UserError);
  CHECK_THROWS_AS(parse_shard("1-3"), UserError);
  CHECK_THROWS_AS(parse_shard("1/3x"), UserError);
  CHECK(parse_shard("2/3") == std::pair<int, int>{2, 3});
}

TEST_CASE("eval.test_error is fixed or varied like any eval key, a bad value names the cell", "[sweep]") {
  const auto varied = SweepSpec::from_string(R"(
[sweep]
cases = 2
[[axis]]
key = "eval.test_error"
values = ["state", "positions"]
)", "criterion.toml");
  REQUIRE(varied.size() == 4);
  REQUIRE(varied.axis_columns() == std::vector<std::string>{"eval.test_error", "seed"});
  CHECK(varied.cell(0).labels == std::vector<std::string>{"state", "0"});
  CHECK(varied.cell(1).config.test_error() == TestError::kState);
  CHECK(varied.cell(2).config.test_error() == TestError::kPositions);
  CHECK(varied.cell(3).labels == std::vector<std::string>{"positions", "1"});

  const auto fixed = SweepSpec::from_string("[fixed.eval]\ntest_error = \"state\"\n", "fixed.toml");
  CHECK(fixed.cell(0).config.test_error() == TestError::kState);
  CHECK(SweepSpec::from_string("[sweep]\ncases = 1\n", "default.toml").cell(0).config.test_error() ==
        TestError::kPositions);

  const auto bad = SweepSpec::from_string("[[axis]]\nkey = \"eval.test_error\"\nvalues = [\"state\", \"rates\"]\n",
                                          "bad.toml");
  CHECK_NOTHROW(bad.cell(0));
  try {
    bad.cell(1);
    FAIL("no error for test_error = 'rates'");
  } catch (const UserError& e) {
    CHECK(std::string(e.what()) == "bad.toml (cell 1): eval.test_error must be positions, state or cart-and-last, got 'rates'");
  }
}

TEST_CASE("shards 1/3, 2/3 and 3/3 are disjoint and together the full grid", "[sweep]") {
  const auto spec = SweepSpec::from_string(
      "[sweep]\ncases = 7\n[[axis]]\nkey = \"decay_steps\"\nrange = { start = 1000, stop = 5000, step = 1000 }\n"
      "[fixed.curriculum]\nvalues = \"1,0.8\"\n",
      "s.toml");
  REQUIRE(spec.size() == 35);
  std::multiset<long> all;
  for (int i = 1; i <= 3; ++i)
    for (long c : spec.shard(i, 3)) all.insert(c);
  REQUIRE(all.size() == 35);
  for (long c = 0; c < 35; ++c) CHECK(all.count(c) == 1);
}

TEST_CASE("results.csv: torn lines are dropped on load, another header is refused", "[sweep]") {
  const auto dir = temp_dir("results");
  const std::string path = dir + "/results.csv";
  {
    ResultsFile f(path, "cell,a,b");
    f.append({"0", "x", "1"});
    f.append({"1", "y", "2"});
    CHECK_THROWS_AS(f.append({"2", "z"}), UserError);
    CHECK_THROWS_AS(f.append({"2", "z,w", "3"}), UserError);
  }
  { std::ofstream(path, std::ios::app) << "2,z"; }  // a crash in the middle of a line
  ResultsFile again(path, "cell,a,b");
  CHECK(again.repaired() == 1);
  REQUIRE(again.rows().size() == 2);
  CHECK(again.rows()[1].fields == std::vector<std::string>{"1", "y", "2"});
  CHECK(read(path) == "cell,a,b\n0,x,1\n1,y,2\n");
  CHECK_THROWS_AS(ResultsFile(path, "cell,a,c"), UserError);
  fs::remove_all(dir);
}

TEST_CASE("a sweep runs every cell once, resumes by skipping, and matches single trainings", "[sweep][run]") {
  const auto spec = SweepSpec::from_string(kTinySpec, "tiny.toml");
  const auto dir = temp_dir("run");
  SweepOptions o;
  o.jobs = 2;
  o.quiet = true;
  const auto r1 = run_sweep(spec, dir, o);
  CHECK(r1.ran == 8);
  CHECK(r1.failed == 0);
  const auto header = results_header(spec);
  auto counts = cell_counts(dir + "/results.csv", header.size());
  REQUIRE(counts.size() == 8);
  for (const auto& [c, n] : counts) CHECK(n == 1);
  CHECK_FALSE(fs::exists(dir + "/cells/3/checkpoints"));
  CHECK(fs::exists(dir + "/cells/3/summary.json"));

  const auto r2 = run_sweep(spec, dir, o);  // nothing left to do
  CHECK(r2.ran == 0);
  CHECK(r2.skipped == 8);

  // A cell trained in a thread beside another equals the same training run alone.
  const auto single = dir + "/single";
  train(spec.cell(5).config, single, false, TrainOptions{true});
  auto strip_time = [](const std::string& csv) {  // wall_s and steps_per_s are the last columns
    std::stringstream in(csv), out;
    std::string line;
    while (std::getline(in, line)) {
      auto cut = line.rfind(',');
      cut = line.rfind(',', cut - 1);
      out << line.substr(0, cut) << "\n";
    }
    return out.str();
  };
  CHECK(strip_time(read(dir + "/cells/5/progress.csv")) == strip_time(read(single + "/progress.csv")));

  // The same directory with another spec is refused instead of mixing two grids.
  const auto other = SweepSpec::from_string(std::string(kTinySpec) + "[fixed.ppo]\nn_epochs = 3\n", "other.toml");
  CHECK_THROWS_AS(run_sweep(other, dir, o), UserError);
  fs::remove_all(dir);
}

TEST_CASE("shard outputs merge to the whole grid, gaps and duplicates are reported", "[sweep][run]") {
  const auto spec = SweepSpec::from_string(kTinySpec, "tiny.toml");
  const auto base = temp_dir("merge");
  std::vector<std::string> dirs;
  for (int i = 1; i <= 3; ++i) {
    SweepOptions o;
    o.quiet = true;
    o.shard_i = i;
    o.shard_n = 3;
    dirs.push_back(fmt::format("{}/shard{}", base, i));
    run_sweep(spec, dirs.back(), o);
  }
  const auto full = merge_sweeps(dirs, base + "/merged");
  CHECK(full.present == 8);
  CHECK(full.missing.empty());
  CHECK(full.duplicates == 0);
  const auto counts = cell_counts(base + "/merged/results.csv", results_header(spec).size());
  CHECK(counts.size() == 8);

  const auto partial = merge_sweeps({dirs[0], dirs[2]}, base + "/partial");
  CHECK(partial.missing == spec.shard(2, 3));
  const auto twice = merge_sweeps({dirs[0], dirs[1], dirs[2], dirs[1]}, base + "/twice");
  CHECK(twice.duplicates == static_cast<long>(spec.shard(2, 3).size()));
  CHECK_THROWS_AS(merge_sweeps({base}, base + "/x"), UserError);  // not a sweep directory
  fs::remove_all(base);
}

TEST_CASE("a sweep killed with SIGKILL and re-run has every cell exactly once", "[sweep][kill]") {
  const auto dir = temp_dir("kill");
  const std::string spec_path = dir + "/spec_in.toml";
  {  // 24 cells of about 0.2 s each
    std::ofstream(spec_path) << kTinySpec << "[[axis]]\nkey = \"ppo.n_epochs\"\nvalues = [2, 4, 6]\n";
  }
  const std::string out = dir + "/out", log = dir + "/log.txt";
  std::vector<std::string> args = {NLINKRL_BINARY, "sweep", spec_path, "--out", out, "--jobs", "2"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  REQUIRE(posix_spawn(&pid, NLINKRL_BINARY, &actions, nullptr, argv.data(), environ) == 0);
  posix_spawn_file_actions_destroy(&actions);
  // Kill it once a few rows are in, while other cells are still running.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  std::size_t rows = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto text = read(out + "/results.csv");
    rows = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
    if (rows >= 4) break;  // header + 3 rows
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  REQUIRE(WIFSIGNALED(status));
  const auto spec = SweepSpec::from_file(spec_path);
  const auto header = results_header(spec);
  const auto before = cell_counts(out + "/results.csv", header.size());
  CHECK(before.size() < 24);  // it really was interrupted

  const std::string rerun = std::string(NLINKRL_BINARY) + " sweep " + spec_path + " --out " + out + " --quiet > " + log;
  REQUIRE(std::system(rerun.c_str()) == 0);
  const auto after = cell_counts(out + "/results.csv", header.size());
  REQUIRE(after.size() == 24);
  for (const auto& [c, n] : after) CHECK(n == 1);
  fs::remove_all(dir);
}
