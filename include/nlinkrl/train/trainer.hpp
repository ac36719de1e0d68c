// A whole training run (paper 2.3-2.5): PPO rollouts on K copies, the evaluation gate after
// each rollout, the curriculum, progress.csv, checkpoints, policy.pt and summary.json.
#pragma once

#include <string>

#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/train/train_summary.hpp"

namespace nlinkrl {

struct TrainOptions {
  bool quiet = false;  // no progress lines on stdout
};

// Runs (or, with resume = true, continues) the training in `run_dir`: config.toml,
// progress.csv, checkpoints/, policy.pt, summary.json. UserError for anything the user can fix.
TrainSummary train(const TrainConfig& config, const std::string& run_dir, bool resume,
                   const TrainOptions& options = {});

}  // namespace nlinkrl
