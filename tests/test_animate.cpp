// nlinkrl animate as a user runs it: the trajectory it draws is `simulate`'s and `eval`'s,
// bad input is one line. (Frame counts of the GIF and MP4: tests/python/test_animate.py.)
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "temp_dir.hpp"

namespace {

using nlinkrl::test::count_lines;
using nlinkrl::test::read_text;
using nlinkrl::test::run_cli;

const std::string kModels = std::string(NLINKRL_SOURCE_DIR) + "/models/";

std::vector<std::vector<double>> read_csv(const std::string& text) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::istringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

std::string join(const std::vector<double>& v, size_t from, size_t to) {
  std::string s;
  for (size_t i = from; i < to; ++i) s += (i > from ? "," : "") + fmt::format("{:.17g}", v[i]);
  return s;
}

}  // namespace

TEST_CASE("animate draws simulate's trajectory under the policy's forces, judged as eval judges", "[cli][animate]") {
  const std::string dir = nlinkrl::test::fresh_dir("animate", "trajectory", true);
  for (const auto& [policy, links, seed] : {std::tuple{"ppo_2link.pt", 2, 31}, std::tuple{"lqr_1link.pt", 1, 5}}) {
    INFO(policy);
    const std::string traj = dir + "/traj.csv";
    const auto r = run_cli(fmt::format("animate {}{} --seed {} --seconds 2 --fps 5 --out {}/a.gif --trajectory {}",
                                       kModels, policy, seed, dir, traj));
    REQUIRE(r.code == 0);
    const auto rows = read_csv(read_text(traj));
    const int d = 2 * links + 2;
    REQUIRE(rows.size() == 101);  // t = 0 and 100 steps of 0.02 s
    REQUIRE(rows[0].size() == static_cast<size_t>(d + 2));

    // The states: `simulate` from the first row under the recorded forces.
    std::string forces;
    for (size_t k = 0; k + 1 < rows.size(); ++k) forces += fmt::format("{:.17g}\n", rows[k].back());
    std::ofstream(dir + "/forces.csv") << forces;
    const auto sim = run_cli(fmt::format("simulate --links {} --state={} --force-csv {}/forces.csv --digits 17", links,
                                         join(rows[0], 1, d + 1), dir));
    REQUIRE(sim.code == 0);
    const auto want = read_csv(sim.out);
    REQUIRE(want.size() == rows.size());
    for (size_t k = 0; k < rows.size(); ++k)
      for (int i = 0; i < d; ++i) REQUIRE(rows[k][1 + i] == Approx(want[k][1 + i]).margin(1e-15).epsilon(0));

    // The forces: the policy's at those states (eval's forward), and the verdict: eval's test 1.
    const auto ev = run_cli(fmt::format("eval {}{} --tests 1 --n-eval 100 --seed {} --json --test-error positions",
                                        kModels, policy, seed));
    REQUIRE(ev.code == 0);
    const auto j = nlohmann::json::parse(ev.out.substr(ev.out.find('{')));
    const double e = j["errors"][0].get<double>();
    double tail = 0;
    for (size_t k = 75; k < rows.size(); ++k)
      for (int i = 0; i <= links; ++i) tail = std::max(tail, std::fabs(rows[k][1 + i]));
    CHECK(tail == Approx(e).margin(1e-15));
    CHECK(r.out.find(fmt::format("e = {:.6g} (positions", e)) != std::string::npos);
    CHECK(r.out.find(j["pass"].get<bool>() ? ": pass" : ": FAIL") != std::string::npos);
  }
}

TEST_CASE("animate without a policy follows a force like simulate", "[cli][animate]") {
  const std::string dir = nlinkrl::test::fresh_dir("animate", "free", true);
  const auto r = run_cli("animate --links 2 --force 1.5 --state=0,0.02,-0.01,0,0,0 --seconds 1 --fps 5 --out " + dir +
                         "/f.gif --trajectory " + dir + "/t.csv");
  REQUIRE(r.code == 0);
  const auto rows = read_csv(read_text(dir + "/t.csv"));
  const auto sim = run_cli("simulate --links 2 --force 1.5 --state=0,0.02,-0.01,0,0,0 --steps 50 --digits 17");
  const auto want = read_csv(sim.out);
  REQUIRE(rows.size() == want.size());
  for (size_t k = 0; k < rows.size(); ++k) {
    CHECK(rows[k].back() == 1.5);
    for (int i = 1; i <= 6; ++i) REQUIRE(rows[k][i] == want[k][i]);
  }
}

TEST_CASE("animate rejects bad input with one line and exit code 2", "[cli][animate][errors]") {
  const std::string dir = nlinkrl::test::fresh_dir("animate", "errors", true);
  const std::string p = kModels + "ppo_1link.pt";
  for (const std::string& args :
       {"animate " + p + " --out " + dir + "/a.png", "animate " + p + " --out " + dir + "/a.gif --fps 0",
        "animate " + p + " --out " + dir + "/a.gif --seconds -1", "animate " + p + " --out " + dir + "/a.gif --seconds 0.3 --fps 7",
        "animate " + p + " --out " + dir + "/a.gif --seconds 600 --fps 100",
        "animate --out " + dir + "/a.gif", "animate " + p + " --force 1 --out " + dir + "/a.gif",
        "animate " + p + " --links 2 --out " + dir + "/a.gif", "animate " + p + " --state=0,0 --out " + dir + "/a.gif",
        "animate " + p + " --compare " + kModels + "ppo_2link.pt --out " + dir + "/a.gif",
        "animate /nonexistent.pt --out " + dir + "/a.gif", "animate " + p + " --out /nonexistent/dir/a.gif",
        "animate " + p + " --layout sideways --out " + dir + "/a.gif",
        "animate --force 1 --seconds 0.04 --fps 50 --out " + dir + "/a.gif",
        "animate --force-csv /nonexistent.csv --out " + dir + "/a.gif",
        "animate " + p + " --out " + dir + "/a.gif --script /nonexistent/animate.py"}) {
    const auto r = run_cli(args);
    INFO(args << " -> " << r.out);
    CHECK(r.code == 2);
    CHECK(count_lines(r.out) == 1);
    CHECK(r.out.rfind("nlinkrl: error:", 0) == 0);
  }
  CHECK(!std::filesystem::exists(dir + "/a.gif"));
  const auto help = run_cli("animate --help");
  CHECK(help.code == 0);
  CHECK(help.out.find("--compare") != std::string::npos);
}
