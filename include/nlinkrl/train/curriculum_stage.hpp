// The curriculum in the training loop (curriculum/curriculum_policy.hpp's per-step and
// per-rollout calls): the spring-dampers handed to the batch before each step until the
// curriculum has finished, the rollout's score for the adaptive rule, its log columns.
#pragma once

#include <memory>
#include <string>

#include "nlinkrl/curriculum/curriculum_policy.hpp"
#include "nlinkrl/curriculum/rollout_score.hpp"
#include "nlinkrl/env/pendulum_batch.hpp"
#include "nlinkrl/env/spring_dampers.hpp"
#include "nlinkrl/train/training_component.hpp"

namespace nlinkrl {

class CurriculumStage : public TrainingComponent {
 public:
  explicit CurriculumStage(std::unique_ptr<CurriculumPolicy> policy) : policy_(std::move(policy)) {}

  void start_rollout() { score_.clear(); }
  // Once finished the coefficients stay exactly zero: they are handed over once, then the
  // batch runs the unassisted system with no per-step curriculum cost at all.
  void before_step(long timesteps, PendulumBatch& envs) {
    if (springs_off_) return;
    policy_->apply(timesteps, envs, springs_);
    springs_off_ = policy_->finished(timesteps);
  }
  void after_step(const PendulumBatch& envs) { score_.add(envs); }  // before reset_done
  void end_rollout() { policy_->on_rollout(score_.value()); }

  double level(long timesteps) const { return policy_->level(timesteps); }  // log column cl_level
  double score() const { return score_.value(); }                         // log column cl_score
  std::string describe() const { return policy_->describe(); }

  const char* name() const override { return "curriculum"; }
  nlohmann::json to_json() const override { return policy_->to_json(); }
  void from_json(const nlohmann::json& j) override { policy_->from_json(j); }

 private:
  std::unique_ptr<CurriculumPolicy> policy_;
  SpringDampers springs_;     // scratch the policy reuses
  bool springs_off_ = false;  // finished, and its zeros handed over
  RolloutScore score_;        // the adaptive rule's input: early terminations count as 0
};

}  // namespace nlinkrl
