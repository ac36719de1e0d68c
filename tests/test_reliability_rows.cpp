// Issue 38 classes 12 and 10: results.csv rows read by the spec's columns and types, and flags
// that do not apply refused. Their inputs are kept as a corpus in tests/regressions/
// (results_csv/, flags/), replayed here: each is exit 2 and one line.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cli_run.hpp"
#include "nlinkrl/sweep/results_file.hpp"
#include "nlinkrl/sweep/sweep_runner.hpp"
#include "nlinkrl/sweep/sweep_spec.hpp"
#include "nlinkrl/util/error.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using nlinkrl::test::count_lines;
using nlinkrl::test::read_text;
using nlinkrl::test::check_one_line_error;
using nlinkrl::test::run_cli;

namespace {

const fs::path kRegressions = fs::path(NLINKRL_SOURCE_DIR) / "tests" / "regressions";
const std::string kRowsSpec = (kRegressions / "results_csv" / "spec.toml").string();

void rows_write(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// A sweep folder of the corpus spec holding `results` (its spec.toml as a sweep writes it).
std::string rows_folder(const std::string& dir, const std::string& results) {
  fs::create_directories(dir);
  rows_write(dir + "/spec.toml", nlinkrl::SweepSpec::from_file(kRowsSpec).canonical());
  rows_write(dir + "/results.csv", results);
  return dir;
}

}  // namespace

TEST_CASE("results.csv rows are read by the spec's columns and types, on a re-run and a merge", "[reliability][results]") {
  const std::string root = nlinkrl::test::fresh_dir("rel", "rows", true);
  const std::string good = read_text((kRegressions / "results_csv_ok" / "all_done.csv").string());
  const std::string header = good.substr(0, good.find('\n'));
  REQUIRE(header == nlinkrl::join_csv(nlinkrl::results_header(nlinkrl::SweepSpec::from_file(kRowsSpec))));
  // A complete sweep is read as done: nothing trained, and it merges.
  {
    const std::string d = rows_folder(root + "/good", good);
    const auto r = run_cli("sweep " + kRowsSpec + " --out " + d);
    INFO(r.out);
    CHECK(r.code == 0);
    CHECK_THAT(r.out, Catch::Contains("4 already done, 0 to run"));
    CHECK(read_text(d + "/results.csv") == good);
    CHECK(run_cli("sweep merge " + d + " --out " + root + "/good_merged").code == 0);
    CHECK(read_text(root + "/good_merged/results.csv") == good);
  }
  // Garbage in a row: named by file and line, nothing trained, the file left as it was.
  struct Case {
    std::string row, expected;
  };
  const std::vector<Case> cases = {
      {"0,0,maybe,abc,x,y,z,w,v,u,t", "line 2: run.action = '0' is not cell 0's value 'continuous'"},
      {"0,continuous,0,maybe,30720,12.5,50,50,0,0,3", "line 2: success = 'maybe' is not true or false"},
      {"0,continuous,0,true,30720,inf,50,50,0,0,3", "line 2: wall_s = 'inf' is not a finite number >= 0"},
      {"0,continuous,0,true,-5,1,50,50,0,0,3", "line 2: timesteps = '-5' is not a whole number >= 0"},
      {"3,discrete,0,true,5,1,50,50,0,0,3", "line 2: seed = '0' is not cell 3's value '1'"},
      {"9,discrete,1,true,5,1,50,50,0,0,3", "line 2: cell '9' is not a cell of this sweep (0..3)"},
      {"1,continuous,1,true,5,1,50,50,0,0", "line 2: 10 values where the header has 11"},
  };
  int k = 0;
  for (const auto& c : cases) {
    const std::string text = header + "\n" + c.row + "\n", d = rows_folder(root + "/bad" + std::to_string(k++), text);
    check_one_line_error("sweep " + kRowsSpec + " --out " + d, "results.csv' " + c.expected);
    CHECK(read_text(d + "/results.csv") == text);
    CHECK(fs::is_empty(d + "/cells"));
    check_one_line_error("sweep merge " + d + " --out " + d + "_merged", "results.csv' " + c.expected);
    CHECK_FALSE(fs::exists(d + "_merged/results.csv"));
  }
  // A changed header: the shard is refused, its rows not dropped in silence.
  const std::string renamed = "cell,run.action,seed,success,steps" + header.substr(header.find(",wall_s"));
  const std::string shard2 = rows_folder(root + "/renamed", renamed + "\n" + good.substr(good.find('\n') + 1));
  const std::string shard1 = rows_folder(root + "/shard1", header + "\n");
  check_one_line_error("sweep merge " + shard1 + " " + shard2 + " --out " + root + "/m",
                      "renamed/results.csv' line 1: the header is not this sweep's: column 5 is 'steps'");
  check_one_line_error("sweep " + kRowsSpec + " --out " + shard2, "column 5 is 'steps' where this sweep has 'timesteps'");
  // Only a last line without its newline is torn (a crash mid-write): dropped, its cell re-run.
  const auto spec = nlinkrl::SweepSpec::from_file(kRowsSpec);
  int torn = -1;
  const auto rows = nlinkrl::parse_results(good + "2,discrete,0,tr", "r.csv", header, nlinkrl::results_row_check(spec), &torn);
  CHECK(torn == 1);
  CHECK(rows.size() == 4);
  CHECK_THROWS_WITH(nlinkrl::parse_results(good + "2,discrete,0,tr\n", "r.csv", header, nlinkrl::results_row_check(spec)),
                    Catch::Contains("'r.csv' line 6: 4 values where the header has 11"));
}

// tests/regressions/results_csv/*.csv: each refused by a re-run and by a merge, one line
// naming the file and line; results_csv_ok/all_done.csv is read as done.
TEST_CASE("regression corpus: results.csv", "[reliability][results][corpus]") {
  const std::string root = nlinkrl::test::fresh_dir("rel", "rows_corpus", true);
  int n = 0;
  for (const auto& e : fs::directory_iterator(kRegressions / "results_csv")) {
    if (e.path().extension() != ".csv") continue;
    INFO(e.path().string());
    const std::string text = read_text(e.path().string());
    const std::string d = rows_folder(root + "/" + e.path().stem().string(), text);
    check_one_line_error("sweep " + kRowsSpec + " --out " + d, d + "/results.csv' line ");
    CHECK(read_text(d + "/results.csv") == text);
    check_one_line_error("sweep merge " + d + " --out " + d + "_m", d + "/results.csv' line ");
    ++n;
  }
  CHECK(n >= 20);
}

TEST_CASE("flags that do not apply are refused, not ignored, a bad decay function name even without a curriculum",
          "[reliability][flags][not-apply]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "flags", true);
  const std::string p = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt";
  const std::string lqr = std::string(NLINKRL_SOURCE_DIR) + "/models/lqr_1link.pt";
  const std::string gif = dir + "/a.gif", short_gif = " --seconds 0.2 --fps 5";
  check_one_line_error("animate " + p + " --out " + gif + " --layout overlay", "--layout requires --compare");
  check_one_line_error("animate " + p + " --out " + gif + " --seed 3 --state 0,0.1,0,0", "--state excludes --seed");
  check_one_line_error("animate --out " + gif + " --force 1 --force-csv " + dir + "/f.csv", "--force excludes --force-csv");
  check_one_line_error("eval " + p + " --dump-count 5", "--dump-count requires --dump-actions");
  check_one_line_error("zone " + p + " --no-plot --overlay " + dir + "/z.csv", "--overlay excludes --no-plot");
  check_one_line_error("zone " + p + " --no-plot --plot-script x.py", "--plot-script excludes --no-plot");
  CHECK_FALSE(fs::exists(gif));
  rows_write(dir + "/cl.toml", "[curriculum]\nfunction = 'nosuch'\n[run]\nmax_steps = 1280\n");
  check_one_line_error("train --config " + dir + "/cl.toml --out " + dir + "/r", "curriculum.function must be linear, exponential, quadratic, sqrt or discrete, got 'nosuch'");
  CHECK_FALSE(fs::exists(dir + "/r/policy.pt"));
  rows_write(dir + "/s.toml", "[sweep]\ncases = 1\n[[axis]]\nkey = 'curriculum.function'\nvalues = ['linear', 'nosuch']\n");
  check_one_line_error("sweep " + dir + "/s.toml --dry-run --out " + dir + "/s", "(cell 1): curriculum.function must be linear");
  // Where they apply, the same flags still work.
  CHECK(run_cli("animate " + p + " --out " + gif + " --layout overlay --compare " + lqr + short_gif).code == 0);
  CHECK(fs::exists(gif));
  CHECK(run_cli("animate " + p + " --out " + gif + " --seed 3" + short_gif).code == 0);
  CHECK(run_cli("eval " + p + " --tests 2 --n-eval 50 --dump-count 5 --dump-actions " + dir + "/d.csv").code == 0);
  CHECK(nlinkrl::test::count_lines(read_text(dir + "/d.csv")) == 6);  // header + 5 states
  CHECK(run_cli("zone " + p + " --no-plot --grid 2 --tests-per-cell 1 --n-eval 50 --out " + dir + "/z").code == 0);
  rows_write(dir + "/cl.toml", "[curriculum]\nfunction = 'sqrt'\n[run]\nmax_steps = 1280\n");
  CHECK(run_cli("sweep " + dir + "/s.toml --dry-run --out " + dir + "/s").code == 2);
  CHECK(run_cli("train --config " + dir + "/cl.toml --out " + dir + "/r2 --quiet").code == 0);
}

// tests/regressions/flags/*.args: each command line exit 2, one line, before any work.
TEST_CASE("regression corpus: flags that do not apply", "[reliability][flags][corpus]") {
  const std::string dir = nlinkrl::test::fresh_dir("rel", "flags_corpus", true);
  const auto here = (kRegressions / "flags").string();
  const auto subst = [&](std::string s) {
    for (const auto& [key, value] :
         {std::pair<std::string, std::string>{"{policy}", std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_1link.pt"},
          {"{lqr}", std::string(NLINKRL_SOURCE_DIR) + "/models/lqr_1link.pt"}, {"{dir}", dir}, {"{here}", here}})
      for (auto at = s.find(key); at != std::string::npos; at = s.find(key)) s.replace(at, key.size(), value);
    return s;
  };
  int n = 0;
  for (const auto& e : fs::directory_iterator(here)) {
    if (e.path().extension() != ".args") continue;
    std::string line = read_text(e.path().string());
    while (!line.empty() && line.back() == '\n') line.pop_back();
    INFO(e.path().string());
    check_one_line_error(subst(line), "");
    CHECK(fs::is_empty(dir));  // nothing written
    ++n;
  }
  CHECK(n >= 10);
}
