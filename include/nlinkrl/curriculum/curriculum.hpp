// Fixed curriculum (paper 2.5, DESIGN "Curriculum"): spring-dampers whose coefficients follow
// a Schedule and a decay function of the training timestep t:
//   k_j(t) = c_j(t),  d_j(t) = zeta * c_j(t),   j = 0 (cart) .. N,
//   c_j(t) = next_j + (current_j - next_j) * g(tau),  tau = (t - T_{i-1}) / (T_i - T_{i-1})
// in stage i (see schedule.hpp), evaluated as g*current + (1-g)*next so that both ends are
// exact: c(T_{i-1}) = c_i and c(T_i) = c_{i+1}. From the last decay step on, c = 0 exactly.
// Units: c_0 and k_0 in N/m, d_0 in N s/m; c_j and k_j in N m/rad, d_j in N m s/rad; zeta in s.
//
// Resume: the coefficients are a pure function of t, so the trainer's timestep counter is
// the whole state; to_json() only records the configuration, from_json() checks it.
//
// Speed: coefficients() runs before every training step, and f^tau alone (glibc pow) costs
// about a fifth of a 1-link step. Being a pure function of the integer t, the coefficients of
// every t < end_step() are computed once, by the same code, into a checked table (when it
// fits in kMaxTableValues doubles): apply() then hands the batch a row with no per-value
// checks, and the results stay bit-identical.
#pragma once

#include <cstddef>
#include <vector>

#include "nlinkrl/curriculum/curriculum_policy.hpp"
#include "nlinkrl/curriculum/decay.hpp"
#include "nlinkrl/curriculum/schedule.hpp"
#include "nlinkrl/env/spring_damper_table.hpp"

namespace nlinkrl {

// Largest coefficient table (2 (N+1) doubles per timestep) a Curriculum precomputes: 32 MiB.
constexpr size_t kMaxTableValues = size_t{1} << 22;

// zeta [s]: damping per unit stiffness, d_j = zeta * k_j (DESIGN default).
constexpr double kDefaultDampingRatio = 0.1;

// UserError unless zeta is finite and >= 0.
void check_damping_ratio(double zeta);

class Curriculum : public CurriculumPolicy {
 public:
  explicit Curriculum(Schedule schedule, DecayFunction function = kDefaultDecayFunction,
                      double factor = kDefaultDecayFactor, double zeta = kDefaultDampingRatio);

  const Schedule& schedule() const { return schedule_; }
  DecayFunction function() const { return function_; }
  double factor() const { return factor_; }
  double zeta() const { return zeta_; }

  // c(t) written to out[0..N] (the control values before the damping ratio).
  void control_values(long t, double* out) const;

  int links() const override { return schedule_.links(); }
  using CurriculumPolicy::coefficients;
  void coefficients(long t, SpringDampers& out) const override;
  void apply(long t, PendulumBatch& envs, SpringDampers& scratch) const override;
  // max_j c_j(t) / max over the schedule of c: 1 at t = 0 for a single stage (then equal to
  // the decay weight g), 0 when finished (and always 0 for an all-zero schedule).
  double level(long t) const override;
  bool finished(long t) const override { return t >= schedule_.end_step(); }
  // True when coefficients() reads a precomputed table (schedules up to kMaxTableValues).
  bool tabulated() const { return !table_.empty(); }
  void on_rollout(double) override {}  // fixed schedule: progress is t alone

  nlohmann::json to_json() const override;
  void from_json(const nlohmann::json& j) override;
  std::string describe() const override;
  // Builds one from to_json() output.
  static Curriculum from_json_config(const nlohmann::json& j);

 private:
  // Weight g of stage i at t, or -1 once finished.
  double weight(long t, size_t& stage) const;
  bool in_table(long t) const { return t >= 0 && t < table_.rows(); }
  // The coefficients computed from the schedule: stiffness to k[0..N], damping to d[0..N].
  void compute(long t, double* k, double* d) const;

  Schedule schedule_;
  DecayFunction function_;
  double factor_, zeta_;
  SpringDamperTable table_;  // row t: the coefficients at t; empty when not tabulated
};

}  // namespace nlinkrl
