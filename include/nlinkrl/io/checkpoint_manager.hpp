// Run-directory checkpoints: checkpoints/policy_<t>.pt (TorchScript controller) and
// checkpoints/resume_<t>.json (the counters and each training component's state),
// both written atomically, the resume file last (it marks the checkpoint complete).
// The newest `keep` checkpoints are kept.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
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

  nlohmann::json to_json() const;
  static RunCounters from_json(const nlohmann::json& j);  // UserError naming a bad field
  void check() const;  // counters >= 0 and consistent; UserError naming the first that is not
};

// Everything a run needs to go on exactly: the loop's counters and each component's own state
// under its name (train/training_component.hpp: "learner", "collector", "curriculum", "gate",
// ...), which the component writes and reads; a component the run does not use is absent.
struct ResumeState {
  static constexpr int kFormatVersion = 2;  // 1: one flat object (before the components)
  RunCounters counters;
  std::map<std::string, nlohmann::json> components;

  bool has(const std::string& name) const { return components.count(name) > 0; }
  // UserError "resume state: no NAME" when it is absent.
  const nlohmann::json& at(const std::string& name) const;

  nlohmann::json to_json() const;
  // The format, the counters and every component's object; UserError naming the first
  // missing or mistyped field. A component's own fields are checked when it reads them.
  static ResumeState from_json(const nlohmann::json& j);
  void check() const { counters.check(); }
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
  // No complete checkpoint (a temporary of one killed mid-write does not count).
  bool empty() const;

 private:
  struct Writer;
  std::string run_dir_;
  int keep_;
  std::shared_ptr<Writer> writer_;  // shared with the queued writes
};

}  // namespace nlinkrl
