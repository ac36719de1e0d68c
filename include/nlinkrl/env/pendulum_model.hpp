// Immutable parameters of the N-link inverted pendulum on a cart (the "mjModel" half).
// Nothing here changes while a PendulumBatch steps; all mutable state lives in the batch.
#pragma once

#include <string>
#include <vector>

#include "nlinkrl/util/choice.hpp"

namespace nlinkrl {

// Physical description of one link (all in SI units).
struct LinkParams {
  double mass = 0.1;            // m_j  [kg]
  double length = 1.0;          // L_j  [m]
  double com = 0.5;             // l_c,j: joint -> centre of mass along the link [m]
  double inertia_joint = 0.05;  // I_j about the link's own joint [kg m^2]
};

// Task definition of DESIGN's table "Task, per number of links" (paper Tables 1-2): what the
// environment needs (forces, thresholds, reward, episodes, resets). The table's two sizes live
// with their users: n_learn in the training config, n_test in the evaluation protocol.
struct TaskParams {
  double force_max = 12.0;        // f_cart [N]: forces are limited to [-f_cart, f_cart]
  double chi_x = 1.2;             // chi_x [m]: termination and reward scale of the tip/cart
  double chi_phi = 0.15707963267948966;  // chi_phi [rad]
  double max_test_error = 0.2;    // chi_test
  double w_p = 0.5;               // reward position weight
  int max_episode_steps = 1280;   // = PPO n_steps
  double x_init = 0.05;           // reset / test initial states uniform in +-x_init
  bool time_limit = true;         // truncate episodes at max_episode_steps; false: only thresholds end them
};

// How the joint friction regularises sign(w) near w = 0 (docs/physics.md).
enum class FrictionLaw { kTanh, kLinear };
template <>
struct ChoiceNames<FrictionLaw> {
  static constexpr std::array<const char*, 2> names{"tanh", "linear"};
};
// How an RL step is integrated (docs/physics.md).
enum class Integrator { kRk4, kGeneralizedAlpha };
template <>
struct ChoiceNames<Integrator> {
  static constexpr std::array<const char*, 2> names{"rk4", "generalized-alpha"};
};

// User-facing knobs that build a model (what --links, --length-scale, ... set).
struct ModelOptions {
  int links = 1;
  double cart_mass = 1.0;
  double link_mass = 0.1;
  double link_length = 1.0;
  double gravity = 9.81;
  double length_scale = 1.0;   // modified environment (paper 3.2)
  double mass_scale = 1.0;     // modified environment (paper 3.2)
  double friction = 0.0;       // f_rel: Coulomb joint torque f_rel*m*g*L
  double friction_eps = 0.01;  // [rad/s] regularisation velocity of sign(w)
  std::string friction_law = "tanh";  // sign(w) as tanh(w/eps) | "linear": w/eps clipped to +-1
  std::string integrator = "rk4";     // | "generalized-alpha" (implicit, restarted every RL step)
  double rho_inf = 0.9;        // generalized-alpha spectral radius at infinite frequency, [0, 1]
  // Each link's inertia about its own joint, as a factor of m L^2: 0.5 is the paper's value
  // (Exudyn's gym example keeps it); a thin rod's is 1/3 (the authors' training library).
  double link_inertia = 0.5;
  int substeps = 0;            // steps per RL step of h = 0.02 s; 0 = RK4 default_substeps(N), generalized-alpha 1
  double dt = 0.02;            // RL step h [s]
};

class PendulumModel {
 public:
  // More links than this are refused (state and mass-matrix sizes stay small and stack-friendly).
  static constexpr int kMaxLinks = 64;

  // Builds and validates; throws nlinkrl::UserError naming the bad value.
  explicit PendulumModel(const ModelOptions& options);
  PendulumModel(const ModelOptions& options, const TaskParams& task);

  // The task values of DESIGN's table for 1, 2, 3 links; N > 3 extrapolates (docs/physics.md).
  static TaskParams default_task(int links);
  // RK4 substeps that keep the 0.02 s step within 1e-4 of a 40x finer integration over 2 s
  // (tests/test_env_physics.cpp): more links, faster modes, more substeps.
  static int default_substeps(int links);

  int links() const { return n_; }
  int state_dim() const { return 2 * n_ + 2; }
  const ModelOptions& options() const { return options_; }
  const TaskParams& task() const { return task_; }
  const std::vector<LinkParams>& link_params() const { return link_; }
  double cart_mass() const { return options_.cart_mass; }
  double gravity() const { return options_.gravity; }
  int substeps() const { return options_.substeps; }
  FrictionLaw friction_law() const { return friction_law_; }
  Integrator integrator() const { return integrator_; }
  double dt() const { return options_.dt; }

  // Constant coefficients of the closed-form mass matrix (see chain_dynamics.hpp).
  double total_mass() const { return total_mass_; }             // M_cart + sum m_j
  const std::vector<double>& a() const { return a_; }           // a_k
  const std::vector<double>& b() const { return b_; }           // b_kl, row-major N x N
  const std::vector<double>& friction_torque() const { return friction_torque_; }  // f_rel m_j g L_j

  // Kinematics and energy of one state s = [x, phi_1..phi_N, xdot, phidot_1..phidot_N].
  double tip_x(const double* s) const;
  double kinetic_energy(const double* s) const;
  double potential_energy(const double* s) const;  // zero at y = 0 of every centre of mass
  double energy(const double* s) const { return kinetic_energy(s) + potential_energy(s); }

  // Component names in state order: x, phi1.., xdot, phi1dot..
  std::vector<std::string> state_names() const;
  std::string describe() const;  // one line, for logs and plot titles

 private:
  ModelOptions options_;
  TaskParams task_;
  int n_ = 1;
  FrictionLaw friction_law_ = FrictionLaw::kTanh;
  Integrator integrator_ = Integrator::kRk4;
  std::vector<LinkParams> link_;
  double total_mass_ = 0;
  std::vector<double> a_, b_, friction_torque_;
};

}  // namespace nlinkrl
