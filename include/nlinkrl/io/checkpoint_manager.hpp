// Run-directory checkpoints: checkpoints/policy_<t>.pt (TorchScript controller) and
// checkpoints/resume_<t>.json (networks, optimiser, RNG, counters, environment, curriculum),
// both written atomically, the resume file last (it marks the checkpoint complete).
// The newest `keep` checkpoints are kept.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlinkrl/io/policy_module.hpp"

namespace nlinkrl {

// A training loop's counters: live in the trainer's loop state, saved in every checkpoint.
struct RunCounters {
  long timesteps = 0;
  int rollouts = 0;
  int evaluations = 0;
  double last_loss = 0;
  bool has_loss = false;
  bool success = false;
  double wall_s = 0;  // at the last checkpoint, or on resume the time already spent
};

// Everything a run needs to go on exactly: its counters, networks, optimiser, generators,
// environments, curriculum and normaliser.
struct ResumeState : RunCounters {
  std::vector<float> params, adam_m, adam_v;
  std::int64_t adam_steps = 0;
  std::string rng_policy, rng_shuffle, rng_env;  // std::mt19937_64 states as text
  std::vector<double> env_states;                // K x (2N+2), column-major as the batch
  std::vector<int> episode_steps;
  std::vector<std::uint8_t> episode_starts;
  nlohmann::json curriculum;
  // The observation normaliser's and reward scaler's state ({"obs_rms": .., "reward": ..});
  // null (and not written) when the run has neither.
  nlohmann::json normalizer;
  // run.hard_starts' pool of failed test starts and its generator; null when off.
  nlohmann::json hard_starts;

  nlohmann::json to_json() const;
  // Reads every field with its type; UserError naming the first missing or mistyped one.
  static ResumeState from_json(const nlohmann::json& j);
  // Every field in range and consistent with the others (counters >= 0, finite numbers, equal
  // sizes, readable generator states); UserError naming the first that is not.
  void check() const;
};

// The text of resume file `path` as latest() reads it: JSON, every field (from_json), check().
// UserError naming the problem.
ResumeState read_resume_state(const std::string& text, const std::string& path);

class CheckpointManager {
 public:
  CheckpointManager(std::string run_dir, int keep);
  ~CheckpointManager();
  CheckpointManager(const CheckpointManager&) = delete;
  CheckpointManager& operator=(const CheckpointManager&) = delete;
  // Writes the checkpoint. While LibTorch's plugin, which writes the policy file, is still
  // being loaded in the background (a training's first half-second), the checkpoint is queued
  // instead and written, in order, by the loading thread: the training does not wait for it.
  void save(const ResumeState& state, const PolicyModuleSpec& policy, const nlohmann::json& meta);
  // Every saved checkpoint on disk (before the run's final files); UserError (one line) of
  // the first that could not be written. save() reports it too.
  void wait();
  // The newest checkpoint that reads, passes ResumeState::check and `fits` (the run's own
  // checks: sizes for its config). A newer one that does not is named on stderr and the next
  // older one is tried. nullopt when there are no checkpoints; UserError when none is usable.
  std::optional<ResumeState> latest(const std::function<void(const ResumeState&)>& fits = {}) const;
  std::string checkpoint_dir() const { return run_dir_ + "/checkpoints"; }

 private:
  struct Writer;
  std::string run_dir_;
  int keep_;
  std::shared_ptr<Writer> writer_;  // shared with the queued writes
};

}  // namespace nlinkrl
