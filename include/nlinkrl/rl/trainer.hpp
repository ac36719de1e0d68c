// A whole training run (paper 2.3-2.5): PPO rollouts on K copies, the evaluation gate after
// each rollout, the curriculum, progress.csv, checkpoints, policy.pt and summary.json.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "nlinkrl/config/train_config.hpp"

namespace nlinkrl {

struct TrainOptions {
  bool quiet = false;  // no progress lines on stdout
};

// Runs (or, with resume = true, continues) the training in `run_dir`; returns summary.json's
// contents. Exceptions: UserError for anything the user can fix.
nlohmann::json train(const TrainConfig& config, const std::string& run_dir, bool resume,
                     const TrainOptions& options = {});

// Builds the configured curriculum (nullptr when none); UserError on a bad one.
class CurriculumPolicy;
std::unique_ptr<CurriculumPolicy> make_curriculum(const CurriculumConfig& c, int links);

}  // namespace nlinkrl
