// Restarts ([run] attempts, --attempts): a training that ends without passing (its budget
// spent, or run.attempt_patience evaluations failed) is started over from a fresh seed, up to
// `attempts` trainings; the run ends with the first that passes. Each attempt is an ordinary training in <run>/attempt_<a>/ (its config.toml, with
// the attempt's seed and attempts = 1, reproduces it alone); <run>/policy.pt and summary.json
// are the last attempt's policy and the run's totals. The success criterion is unchanged, and
// the fresh sets (reeval) only judge: no restart is decided on them.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "nlinkrl/config/train_config.hpp"
#include "nlinkrl/train/trainer.hpp"

namespace nlinkrl {

// The seed of attempt a (1-based): the run's own seed for the first, so a run that passes at
// once is the single training of that seed; a hash of (seed, a) under its own tag after it.
std::uint64_t attempt_seed(std::uint64_t seed, int attempt);

// The directory of attempt a inside the run directory.
std::string attempt_dir(const std::string& run_dir, int attempt);

// One attempt's training: its config (attempts = 1), its folder, whether it goes on from a checkpoint.
using TrainOne = std::function<TrainSummary(const TrainConfig& one, const std::string& dir, bool resume)>;

// train() for config.attempts > 1: each attempt in turn through train_one (an outer loop over
// single trainings), resuming the one a stopped run was in.
TrainSummary train_attempts(const TrainConfig& config, const std::string& run_dir, bool resume,
                            const TrainOptions& options, const TrainOne& train_one);

}  // namespace nlinkrl
