// What a training run ends with, as its summary.json: the outcome, the last evaluation, the
// fresh test sets, where the time went and, with run.attempts, every attempt.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlinkrl/eval/test_error.hpp"

namespace nlinkrl {

// What a run ends with (summary.json): the outcome, the last evaluation, the fresh test sets.
struct TrainSummary {
  struct ReevalSet {
    std::uint64_t seed = 0;
    int passed = 0, tests = 0;
    bool pass = false;
  };
  bool success = false;
  long timesteps = 0;
  double wall_s = 0;
  int eval_passed = 0;  // of the last evaluation; 0 if it stopped at its first failed test
  bool eval_stopped_early = false;
  int eval_tests = 0;
  TestError test_error = TestError::kPositions;
  int evaluations = 0;
  std::uint64_t seed = 0;
  int links = 0;
  std::string action;
  int copies = 1;
  std::string curriculum;
  std::vector<ReevalSet> reeval;
  double rollout_s = 0, update_s = 0, eval_s = 0;  // this session's time, by phase
  double confirm_s = 0;  // of eval_s: the confirmation sets and the hard-start pool
  // run.attempts > 1 (train/attempts.hpp): every training made, in order; the fields above
  // are then the last one's, with timesteps, wall_s, evaluations and the times summed.
  struct Attempt {
    std::uint64_t seed = 0;
    bool success = false;
    long timesteps = 0;
    double wall_s = 0;
    int evaluations = 0;
  };
  std::vector<Attempt> attempts;

  int reeval_passed() const;
  int reeval_tests() const;
  nlohmann::json to_json() const;
  // The summary.json of to_json(); UserError naming `origin` if a field is missing or mistyped.
  static TrainSummary from_json(const nlohmann::json& j, const std::string& origin);
};

}  // namespace nlinkrl
