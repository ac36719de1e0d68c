// A whole training run (paper 2.3-2.5): PPO rollouts on K copies, the evaluation gate after
// each rollout, the curriculum, progress.csv, checkpoints, policy.pt and summary.json.
#pragma once

#include <cstddef>

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "nlinkrl/config/train_config.hpp"

namespace nlinkrl {

struct TrainOptions {
  bool quiet = false;  // no progress lines on stdout
};

// UserError "training diverged at T timesteps ..." unless the loss and every parameter are
// finite; called after each update, so no policy file is ever written from a diverged network.
void require_finite_training(double loss, const float* params, std::size_t n_params, long timesteps,
                             double learning_rate);

// Runs (or, with resume = true, continues) the training in `run_dir`; returns summary.json's
// contents. Exceptions: UserError for anything the user can fix.
nlohmann::json train(const TrainConfig& config, const std::string& run_dir, bool resume,
                     const TrainOptions& options = {});

// Builds the configured curriculum (nullptr when none); UserError on a bad one.
class CurriculumPolicy;
std::unique_ptr<CurriculumPolicy> make_curriculum(const CurriculumConfig& c, int links);

}  // namespace nlinkrl
