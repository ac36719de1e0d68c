// `nlinkrl robustness`: the grid of model errors (and of delay and noise), each cell equal to what `nlinkrl eval` gives
// under the same modified system and tests (the policy, and the LQR file `nlinkrl lqr` makes),
// independent of the threads; bad input is one line and exit 2.
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "nlinkrl/eval/robustness.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;

namespace {

// robustness.csv as condition -> its columns by header name.
std::map<std::string, std::map<std::string, std::string>> robustness_test_rows(const std::string& csv) {
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::istringstream h(line);
    for (std::string cell; std::getline(h, cell, ',');) header.push_back(cell);
  }
  std::map<std::string, std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::map<std::string, std::string> row;
    size_t i = 0;
    for (std::string cell; std::getline(l, cell, ','); ++i)
      if (i < header.size()) row[header[i]] = cell;
    rows[row["condition"]] = row;
  }
  return rows;
}

int robustness_test_eval_passed(const std::string& policy, const std::string& model_flags, const std::string& proto) {
  const auto r = test::run_cli(fmt::format("eval {} {} {} --json", policy, model_flags, proto), false);
  INFO(r.out);
  REQUIRE(r.code == 0);
  return nlohmann::json::parse(r.out).at("passed").get<int>();
}

}  // namespace

TEST_CASE("robustness grid: the named model-error conditions", "[robustness]") {
  ModelOptions nominal;
  nominal.links = 2;
  const auto conditions = model_error_conditions(nominal);
  std::vector<std::string> names;
  for (const auto& c : conditions) names.push_back(c.name);
  CHECK(names == std::vector<std::string>{"nominal", "length x0.8", "length x0.9", "length x1.1", "length x1.2",
                                          "mass x0.8", "mass x0.9", "mass x1.1", "mass x1.2", "f_rel 0.01",
                                          "f_rel 0.02", "delay 1", "delay 2", "noise 0.001", "noise 0.01"});
  // Each changes one thing, relative to the nominal system.
  nominal.length_scale = 1.5;
  nominal.friction = 0.01;
  nominal.friction_eps = 0.05;
  for (const auto& c : model_error_conditions(nominal)) {
    INFO(c.name);
    RobustnessSystem s{nominal, SensorActuator{}};
    c.apply(s);
    CHECK(s.model.mass_scale == (c.family == "mass" ? c.value : 1.0));
    CHECK(s.model.length_scale == (c.family == "length" ? 1.5 * c.value : 1.5));
    CHECK(s.model.friction == (c.family == "friction" ? c.value : 0.01));
    CHECK(s.model.friction_eps == 0.05);
    CHECK(s.sensor.delay == (c.family == "delay" ? static_cast<int>(c.value) : 0));
    CHECK(s.sensor.noise == (c.family == "noise" ? std::vector<double>{c.value} : std::vector<double>{}));
    CHECK(s.sensor.quantum == 0);
    CHECK(s.sensor.lag == 0);
  }
  // The nominal f_rel is not repeated as a friction condition.
  int frictions = 0;
  for (const auto& c : model_error_conditions(nominal)) frictions += c.family == "friction";
  CHECK(frictions == 2);
  CHECK(model_error_families(nominal)[2].nominal_value == 0.01);
  CHECK(model_error_families(nominal).size() == 5);
  CHECK(model_error_families(nominal)[4].name == "noise");
  CHECK(model_error_families(nominal)[4].categorical);
}

TEST_CASE("robustness: every cell is nlinkrl eval on that system, for any threads", "[robustness][cli]") {
  const std::string dir = test::fresh_dir("robustness", "cli", true);
  const std::string policy = std::string(NLINKRL_SOURCE_DIR) + "/models/ppo_2link.pt";
  const std::string proto = "--tests 8 --n-eval 1500 --seed 4";
  const auto one = test::run_cli(fmt::format("robustness {} --out {}/t1 {} --threads 1 --no-plot", policy, dir, proto));
  INFO(one.out);
  REQUIRE(one.code == 0);
  CHECK(one.out.find("[30/30]") != std::string::npos);  // progress, one line per pair
  const auto two = test::run_cli(fmt::format("robustness {} --out {}/t2 {} --threads 2 --no-plot", policy, dir, proto));
  REQUIRE(two.code == 0);
  const std::string csv = test::read_text(dir + "/t1/robustness.csv");
  CHECK(csv == test::read_text(dir + "/t2/robustness.csv"));
  const auto rows = robustness_test_rows(csv);
  REQUIRE(rows.size() == 15);

  // The reference is the file `nlinkrl lqr` writes for this system.
  const auto lqr = test::run_cli(fmt::format("lqr --links 2 --out {}/lqr.pt", dir));
  REQUIRE(lqr.code == 0);
  const std::map<std::string, std::string> flags = {{"nominal", ""},
                                                    {"length x1.2", "--length-scale 1.2"},
                                                    {"mass x0.8", "--mass-scale 0.8"},
                                                    {"f_rel 0.01", "--friction 0.01"},
                                                    {"f_rel 0.02", "--friction 0.02"},
                                                    {"delay 2", "--delay 2"},
                                                    {"noise 0.01", "--obs-noise 0.01"}};
  int differ = 0;  // conditions where the two controllers differ: the check sees something
  for (const auto& [name, f] : flags) {
    INFO(name);
    REQUIRE(rows.count(name) == 1);
    const auto& row = rows.at(name);
    CHECK(row.at("policy_tests") == "8");
    CHECK(std::stoi(row.at("policy_passed")) == robustness_test_eval_passed(policy, f, proto));
    CHECK(std::stoi(row.at("reference_passed")) == robustness_test_eval_passed(dir + "/lqr.pt", f, proto));
    differ += row.at("policy_passed") != row.at("reference_passed");
  }
  // The shipped 2-link policy loses its tests under f_rel 0.02 (its zone vanishes there, docs/zones.md).
  CHECK(rows.at("f_rel 0.02").at("policy_passed") != "8");
  CHECK(differ >= 1);

  // --against names the other controller: the LQR file gives the default's columns.
  const auto against = test::run_cli(
      fmt::format("robustness {} --against {}/lqr.pt --out {}/a {} --threads 2", policy, dir, dir, proto));
  INFO(against.out);
  REQUIRE(against.code == 0);
  CHECK(test::read_text(dir + "/a/robustness.csv") == csv);
  const std::string png = test::read_text(dir + "/a/robustness.png");
  CHECK(png.substr(0, 8) == "\x89PNG\r\n\x1a\n");
  const auto j = nlohmann::json::parse(test::read_text(dir + "/a/robustness.json"));
  CHECK(j["conditions"].size() == 15);
  CHECK(j["conditions"][14]["sensor_actuator"]["obs_noise"] == nlohmann::json::array({0.01}));
  CHECK(j["subjects"][1]["file"] == dir + "/lqr.pt");
  CHECK(j["protocol"]["tests"] == 8);
}

TEST_CASE("robustness: bad input is one line and exit 2", "[robustness][cli]") {
  const std::string dir = test::fresh_dir("robustness", "errors", true);
  const std::string models = std::string(NLINKRL_SOURCE_DIR) + "/models/";
  for (const std::string& args :
       {fmt::format("robustness {}/missing.pt --out {}", dir, dir),
        fmt::format("robustness {}ppo_2link.pt --against {}lqr_1link.pt --out {}", models, models, dir),
        fmt::format("robustness {}ppo_2link.pt --threads 0 --out {}", models, dir),
        fmt::format("robustness {}ppo_2link.pt --tests 0 --out {}", models, dir),
        fmt::format("robustness {}ppo_2link.pt --out /proc/nlinkrl-no-such/x", models)}) {
    INFO(args);
    const auto r = test::run_cli(args);
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(test::count_lines(r.out) == 1);
  }
  const auto help = test::run_cli("robustness --help");
  CHECK(help.code == 0);
  CHECK(help.out.find("--against") != std::string::npos);
}
