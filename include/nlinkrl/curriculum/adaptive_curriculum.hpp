// Adaptive curriculum (beyond the paper; docs/curriculum.md): only the initial control values
// c0 are given; the assistance level l in [0, 1] follows the agent's performance instead of
// a fixed list of decay steps. Coefficients: k_j = l * c0_j, d_j = zeta * l * c0_j.
//
// Rule, applied once per rollout by update(score), score being RolloutScore::value(): the
// rollout's mean per-step reward with steps lost to early terminations counted as 0 (the
// plain mean per-step reward cannot tell a falling policy from a balancing one, see
// rollout_score.hpp):
//   finished (l == 0):              nothing changes, ever again;
//   score >= threshold:             l <- l * (1 - step), and l <- 0 if that is below floor;
//   score <  lower_threshold:       l <- min(1, l + restore);
//   otherwise (or not finite):      l unchanged.
// Deterministic; the whole mutable state is AdaptiveState (saved by to_json()).
#pragma once

#include <vector>

#include "nlinkrl/curriculum/curriculum.hpp"
#include "nlinkrl/curriculum/curriculum_policy.hpp"

namespace nlinkrl {

// Defaults and their reasons: docs/curriculum.md, "Adaptive curriculum".
struct AdaptiveParams {
  double threshold = 0.8;        // good rollout (score >= this): withdraw help
  double lower_threshold = 0.5;  // poor rollout (score < this): give some help back
  double step = 0.25;            // fraction of the remaining help withdrawn per good rollout
  double restore = 0.05;         // level added back per poor rollout (absolute, capped at 1)
  double floor = 0.02;           // below this the help is dropped to exactly 0 for good

  // UserError naming the bad value: thresholds finite with lower_threshold <= threshold,
  // 0 < step < 1, 0 <= restore <= 1, 0 <= floor < 1.
  void check() const;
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
