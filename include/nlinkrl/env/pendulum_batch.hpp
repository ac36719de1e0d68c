// K copies of the pendulum stepped together (the "mjData" half, batched).
// State is one contiguous K x (2N+2) column-major array: row k is copy k, column i is state
// component i (x, phi_1..phi_N, xdot, phidot_1..phidot_N) of every copy.
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "nlinkrl/env/chain_dynamics.hpp"
#include "nlinkrl/env/generalized_alpha.hpp"
#include "nlinkrl/env/pendulum_model.hpp"
#include "nlinkrl/env/spring_damper_table.hpp"
#include "nlinkrl/env/spring_dampers.hpp"

namespace nlinkrl {

class PendulumBatch {
 public:
  // The batch keeps its own copy of the model (no reference to outlive), which its dynamics
  // and integrator refer to. A copy gets its own model and scratch and then steps exactly as
  // the original would (same states, coefficients, counters and RNG).
  PendulumBatch(const PendulumModel& model, int copies, std::uint64_t seed = 0);
  PendulumBatch(const PendulumBatch& other);
  PendulumBatch& operator=(const PendulumBatch&) = delete;

  const PendulumModel& model() const { return model_; }
  int copies() const { return k_; }
  int state_dim() const { return model_.state_dim(); }

  Eigen::MatrixXd& states() { return state_; }
  const Eigen::MatrixXd& states() const { return state_; }

  // Curriculum input: coefficients per part (cart + each joint), the same for every copy.
  // Throws UserError on a wrong length or a negative or non-finite value.
  void set_spring_dampers(const SpringDampers& sd);
  // The same from one row of a table checked when it was made (a curriculum's per-step
  // hand-over): no checks and no copy, the batch reads the row in place, so the table must
  // outlive its use here (until the next set_spring_dampers). UserError if the table is for
  // another number of links or has no such row.
  void set_spring_dampers(const SpringDamperTable& table, long row);
  // A copy of the coefficients in use: N + 1 of each kind, zeros where none were given.
  SpringDampers spring_dampers() const;

  // Advance every copy by one RL step h with the model's integrator (model.substeps() steps
  // of h/substeps of RK4 or generalized-alpha), the force on each cart held constant [N].
  // No reward, no flags, no allocation.
  void integrate(const double* forces);

  // integrate(), then per copy the reward of Eq. 1, the termination flag (|x| > chi_x or
  // any |phi_j| > chi_phi, or a non-finite state) and the truncation flag (episode length
  // reached without termination; never without the task's time limit). Episode counters
  // advance; nothing is reset here.
  void step(const double* forces);

  const Eigen::VectorXd& rewards() const { return reward_; }
  const std::vector<std::uint8_t>& terminated() const { return terminated_; }
  const std::vector<std::uint8_t>& truncated() const { return truncated_; }
  const std::vector<int>& episode_steps() const { return episode_steps_; }

  // Reward of Eq. 1 and the termination test for one state row (also used by tests).
  double reward_of(int copy) const;
  bool out_of_bounds(int copy) const;

  // Reset copy i: every component uniform in +-x_init from this batch's seeded RNG.
  void reset(int copy);
  void reset_all();
  // Reset exactly the copies whose last step() terminated or truncated them.
  void reset_done();

  std::mt19937_64& rng() { return rng_; }
  const std::mt19937_64& rng() const { return rng_; }
  // Restores a saved episode counter (training resume).
  void set_episode_steps(int copy, int steps) { episode_steps_[copy] = steps; }

 private:
  const PendulumModel model_;
  int k_;
  Eigen::MatrixXd state_, stage_, k1_, k2_, k3_, k4_;
  ChainDynamics dynamics_;
  std::optional<GeneralizedAlpha> alpha_;      // its scratch, with that integrator only
  SpringDampers springs_;                      // set by the checked set_spring_dampers
  const SpringDamperTable* table_ = nullptr;   // or a table's row, read in place
  long table_row_ = 0;
  bool has_springs_ = false;
  SpringDamperView coefficients() const;  // the row or springs_, whichever is in use
  Eigen::VectorXd reward_;
  std::vector<std::uint8_t> terminated_, truncated_;
  std::vector<int> episode_steps_;
  std::mt19937_64 rng_;
};

}  // namespace nlinkrl
