// The adaptive curriculum's level is part of the trainer's resume state: a run stopped
// mid-curriculum and resumed equals an uninterrupted one, level column included.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "nlinkrl/curriculum/adaptive_curriculum.hpp"
#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/util/threads.hpp"
#include "nlinkrl/train/trainer.hpp"
#include "temp_dir.hpp"

using namespace nlinkrl;
namespace fs = std::filesystem;

namespace {

std::string fresh_dir(const std::string& name) { return test::fresh_dir("clresume", name, false); }

// progress.csv rows without the wall-clock columns; also the cl_level column alone.
std::vector<std::string> rows_of(const std::string& dir, std::vector<double>* levels = nullptr) {
  std::ifstream in(dir + "/progress.csv");
  std::vector<std::string> rows, header;
  std::string line;
  size_t level_col = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (header.empty()) {
      header = cells;
      level_col = std::find(header.begin(), header.end(), "cl_level") - header.begin();
      continue;
    }
    if (levels) levels->push_back(std::stod(cells.at(level_col)));
    cells.resize(cells.size() - 2);
    std::string joined;
    for (const auto& c : cells) joined += c + ",";
    rows.push_back(joined);
  }
  return rows;
}

// 1 link, seed 5, the adaptive rule from [1 0.8], no fresh test sets.
TrainConfig adaptive_config() {
  TrainConfig c = TrainConfig::defaults(1);
  c.seed = 5;
  c.eval.reeval_sets = 0;
  c.curriculum.values = "1,0.8";
  c.curriculum.adaptive = true;
  return c;
}

}  // namespace

TEST_CASE("adaptive curriculum: stopped and resumed mid-curriculum equals an uninterrupted run",
          "[curriculum][train][resume]") {
  use_threads(1);
  const std::string a = fresh_dir("resumed"), b = fresh_dir("straight");
  TrainConfig c = adaptive_config();
  c.checkpoint_every = 1;
  c.max_steps = 2 * 1280;  // two rollouts: level in (0, 1) with the defaults
  train(c, a, false, {true});
  const auto mid = CheckpointManager(a, 3).latest();
  REQUIRE(mid);
  const double saved = mid->at("curriculum").at("state").at("level").get<double>();
  CHECK(saved > 0.0);
  CHECK(saved < 1.0);
  CHECK(mid->at("curriculum").at("state").at("rollouts").get<long>() == 2);

  c.max_steps = 12 * 1280;  // beyond max_rollouts(): the help must be gone by then
  train(c, a, true, {true});
  train(c, b, false, {true});
  std::vector<double> levels;
  const auto ra = rows_of(a), rb = rows_of(b, &levels);
  CHECK(ra == rb);
  REQUIRE(levels.size() == 12);
  for (size_t i = 1; i < levels.size(); ++i) CHECK(levels[i] <= levels[i - 1]);
  CHECK(levels.at(AdaptiveParams{}.max_rollouts() - 1) == 0.0);
  const auto end = CheckpointManager(a, 3).latest();
  REQUIRE(end);
  CHECK(end->at("curriculum").at("state").at("level").get<double>() == 0.0);
}

TEST_CASE("the adaptive rule's parameters from the config reach the trainer", "[curriculum][train]") {
  use_threads(1);
  const std::string dir = fresh_dir("params");
  TrainConfig c = adaptive_config();
  c.curriculum.adaptive_params = {0.9, 0.95, 0.001};
  c.max_steps = 2 * 1280;
  train(c, dir, false, {true});
  std::vector<double> levels;
  rows_of(dir, &levels);
  REQUIRE(levels.size() == 2);
  // min_step 0.9: at most a tenth of the help is left after each rollout (the defaults,
  // 0.5-0.8 per rollout, would leave at least 0.2 and 0.04).
  CHECK(levels[0] <= 0.1 + 1e-12);
  CHECK(levels[0] >= 0.05 - 1e-12);
  CHECK(levels[1] <= 0.01 + 1e-12);
  // And the resume state records them, so a resume cannot change them silently.
  const auto saved = CheckpointManager(dir, 3).latest();
  REQUIRE(saved);
  CHECK(saved->at("curriculum").at("min_step").get<double>() == 0.9);
}
