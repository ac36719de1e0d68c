// A run's checkpoints (io/checkpoint_manager.hpp) as loops over its components: a checkpoint
// is the loop's counters and each component's state under its name (training_component.hpp).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nlinkrl/io/checkpoint_manager.hpp"
#include "nlinkrl/train/training_component.hpp"

namespace nlinkrl {

class RunCheckpoints {
 public:
  // steps_per_rollout: n_steps x copies, what the counters must be a whole number of.
  RunCheckpoints(const std::string& run_dir, int keep, long steps_per_rollout)
      : manager_(run_dir, keep), steps_per_rollout_(steps_per_rollout) {}

  void save(const RunCounters& counters, const std::vector<TrainingComponent*>& components,
            const PolicyModuleSpec& policy, const nlohmann::json& meta);
  // Every saved checkpoint on disk; UserError if one could not be written (CheckpointManager::wait).
  void wait() { manager_.wait(); }
  // The newest checkpoint that fits: every component in use has its state there (and nothing
  // else is), and takes it; its counters. A checkpoint that does not fit is named and the next
  // older one tried (its states overwrite all). nullopt when there is none.
  std::optional<RunCounters> restore(const std::vector<TrainingComponent*>& components) const;

 private:
  void load(const ResumeState& s, const std::vector<TrainingComponent*>& components) const;
  CheckpointManager manager_;
  long steps_per_rollout_;
};

}  // namespace nlinkrl
