// Schedule of curriculum control values (paper 2.5, Table 3: "control values", "decay steps").
//
// A schedule is a list of stages i = 0..S-1. Stage i holds a control-value vector
// c_i = [c_cart, c_1..c_N] (N+1 values, finite, >= 0) and its decay step T_i: the training
// timestep at which stage i ENDS, i.e. at which the NEXT stage's values are reached.
// During [T_{i-1}, T_i) (T_{-1} = 0) the values move from c_i towards c_{i+1} along the
// decay function; the last stage moves towards all zeros, and from T_{S-1} on every value is
// exactly 0. Decay steps are > 0 and strictly increasing.
//
// Text form (CLI, config, sweeps, logs): stages separated by ';', each "VALUES@T_i":
//   "1,8@5000;0.5,4@9000"  = start at [1, 8], reach [0.5, 4] at t = 5000, reach 0 at 9000.
//   "1,0.8@7000"           = the paper's usual case: [1, 0.8] decaying to 0 at T = 7000.
//
// Units: a control value IS the stiffness coefficient, N/m for the cart (index 0) and
// N m/rad for joint j; the damping is zeta * c (see curriculum.hpp).
#pragma once

#include <string>
#include <vector>

namespace nlinkrl {

struct ScheduleStage {
  std::vector<double> values;  // c_i: cart first, then joints 1..N
  long decay_step = 0;         // T_i: timestep at which the next stage's values are reached
};

class Schedule {
 public:
  // Validates (UserError naming the stage and the bad value). links > 0 also requires
  // links + 1 values per stage; links = 0 takes N from the first stage (N >= 1).
  explicit Schedule(std::vector<ScheduleStage> stages, int links = 0);

  // One vector decaying to zero at decay_step (the paper's usual case).
  static Schedule from_values(const std::vector<double>& values, long decay_step, int links = 0);
  static Schedule from_values(const std::string& values, long decay_step, int links = 0);
  // The text form above; links is required so a vector of the wrong length is caught here.
  static Schedule parse(const std::string& text, int links);

  const std::vector<ScheduleStage>& stages() const { return stages_; }
  int parts() const { return static_cast<int>(stages_.front().values.size()); }  // N + 1
  int links() const { return parts() - 1; }
  long end_step() const { return stages_.back().decay_step; }  // T_{S-1}
  // Index i of the stage active at timestep t (T_{i-1} <= t < T_i; t < 0 counts as stage 0),
  // or stages().size() once t >= end_step().
  size_t stage_at(long t) const;
  // Start of stage i: T_{i-1}, or 0 for the first stage.
  long stage_begin(size_t i) const { return i == 0 ? 0 : stages_[i - 1].decay_step; }
  // Largest control value over all stages (the reference of a curriculum's level).
  double max_value() const { return max_value_; }

  // Text form, round-trips exactly through parse() (shortest exact decimal per value).
  std::string to_string() const;

  bool operator==(const Schedule& o) const;
  bool operator!=(const Schedule& o) const { return !(*this == o); }

 private:
  std::vector<ScheduleStage> stages_;
  double max_value_ = 0;
};

// Control-value vector check shared with the adaptive curriculum: links + 1 values (links = 0:
// any length >= 2), each finite and >= 0. `what` names the vector in the message.
void check_control_values(const std::vector<double>& values, int links, const std::string& what);

}  // namespace nlinkrl
