// The one interface the trainer holds: a fixed schedule (Curriculum) or the adaptive rule
// (AdaptiveCurriculum) turn training progress into spring-damper coefficients.
//
// Per env step:   policy.apply(t, batch, scratch);   (= coefficients(t) into the batch)
//                 batch.step(f); score.add(batch); batch.reset_done();   (rollout_score.hpp)
// Per rollout:    policy.on_rollout(score.value()); score.clear(); log policy.level(t);
// Resume:         save policy.to_json(); later make_curriculum(json) or policy.from_json(json).
// Once finished(t), coefficients(t) are exactly zero and PendulumBatch takes its unassisted
// path, so stepping is bit-identical to an environment that never had a curriculum.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "nlinkrl/env/spring_dampers.hpp"

namespace nlinkrl {

class PendulumBatch;

class CurriculumPolicy {
 public:
  virtual ~CurriculumPolicy() = default;

  virtual int links() const = 0;
  // k_j and d_j = zeta * k_j at timestep t, j = 0 (cart) .. N. Reuses out's vectors, so
  // after the first call no heap allocation happens.
  virtual void coefficients(long t, SpringDampers& out) const = 0;
  SpringDampers coefficients(long t) const {
    SpringDampers out;
    coefficients(t, out);
    return out;
  }
  // Hands coefficients(t) to the batch before a step. scratch: caller-owned storage reused
  // across calls; a Curriculum with a precomputed table never touches it.
  virtual void apply(long t, PendulumBatch& envs, SpringDampers& scratch) const;
  // Assistance left, 1 = full initial help, 0 = none (for progress logs).
  virtual double level(long t) const = 0;
  // No assistance any more, now and for every later t (coefficients exactly zero).
  virtual bool finished(long t) const = 0;
  // Called by the trainer after each rollout with RolloutScore::value() (rollout_score.hpp).
  virtual void on_rollout(double score) = 0;

  // Self-describing configuration plus mutable state ({"type": "schedule" | "adaptive", ...}).
  virtual nlohmann::json to_json() const = 0;
  // Restores the mutable state saved by to_json(); UserError if the saved configuration
  // differs from this object's (a resume must not silently change the curriculum).
  virtual void from_json(const nlohmann::json& j) = 0;
  // One line for logs, e.g. "schedule 1,0.8@7000 exponential f=0.005 zeta=0.1".
  virtual std::string describe() const = 0;
};

// Rebuilds either kind from to_json() output (configuration and state); UserError on a
// malformed object. Defined in curriculum_policy.cpp.
std::unique_ptr<CurriculumPolicy> make_curriculum(const nlohmann::json& j);

}  // namespace nlinkrl
