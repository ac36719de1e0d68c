// Adaptive curriculum (beyond the paper; docs/curriculum.md): only the initial control values
// c0 are given; the assistance level l in [0, 1] is withdrawn at a pace set by the agent's
// performance instead of by a list of decay steps. Coefficients: k_j = l * c0_j,
// d_j = zeta * l * c0_j.
//
// Rule, applied once per rollout by update(score), score being RolloutScore::value() (the
// rollout's mean normalised episode return, in [0, 1]; rollout_score.hpp):
//   w = min_step + (max_step - min_step) * clamp(score, 0, 1)     (NaN score: w = min_step)
//   l <- l * (1 - w), and l <- 0 (for good) once that is below floor.
// The level never rises: every rollout withdraws at least min_step of the help left, so it
// reaches exactly 0 after at most max_rollouts() rollouts whatever the scores; an agent that
// copes (score near 1) is weaned up to max_step per rollout. Deterministic; the whole
// mutable state is AdaptiveState (saved by to_json()).
#pragma once

#include <vector>

#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/curriculum/curriculum_policy.hpp"

namespace nlinkrl {

// The defaults, in one place; their reasons: docs/curriculum.md, "Adaptive curriculum".
struct AdaptiveParams {
  double min_step = 0.5;  // fraction of the remaining help withdrawn per rollout at score 0
  double max_step = 0.8;  // ... at score 1 (linear in between)
  double floor = 0.05;    // below this the help is dropped to exactly 0 for good

  // UserError naming the bad value: 0 < min_step <= max_step < 1, 0 < floor < 1. Names are
  // written where + name + field, e.g. "curriculum." + "adaptive_" + "min_step" for a config.
  void check(const char* where = "adaptive curriculum ", const char* name = "") const;
  // Upper bound on the rollouts from level 1 to 0: the smallest n with (1-min_step)^n < floor.
  int max_rollouts() const;
  bool operator==(const AdaptiveParams& o) const;
  bool operator!=(const AdaptiveParams& o) const { return !(*this == o); }
};

struct AdaptiveState {
  double level = 1.0;  // l: 1 = the full c0, 0 = finished
  long rollouts = 0;   // update() calls so far (for logs)
};

class AdaptiveCurriculum : public CurriculumPolicy {
 public:
  // links > 0 requires links + 1 values; 0 takes N from c0.
  explicit AdaptiveCurriculum(std::vector<double> control_values, AdaptiveParams params = {},
                              double zeta = kDefaultDampingRatio, int links = 0);

  void update(double score);
  const AdaptiveState& state() const { return state_; }
  // UserError unless 0 <= level <= 1 (and level == 0 or >= floor) and rollouts >= 0.
  void restore(const AdaptiveState& s);

  const std::vector<double>& control_values() const { return c0_; }
  const AdaptiveParams& params() const { return params_; }
  double zeta() const { return zeta_; }

  int links() const override { return static_cast<int>(c0_.size()) - 1; }
  using CurriculumPolicy::coefficients;
  void coefficients(long t, SpringDampers& out) const override;  // t unused
  double level(long) const override { return state_.level; }
  bool finished(long) const override { return state_.level == 0.0; }
  void on_rollout(double score) override { update(score); }

  nlohmann::json to_json() const override;
  void from_json(const nlohmann::json& j) override;
  std::string describe() const override;
  // Builds one (configuration and state) from to_json() output.
  static AdaptiveCurriculum from_json_config(const nlohmann::json& j);

 private:
  std::vector<double> c0_;
  AdaptiveParams params_;
  double zeta_;
  AdaptiveState state_;
};

}  // namespace nlinkrl
