#include "nlinkrl/env/pendulum_model.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw UserError(what);
}

bool positive_finite(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

TaskParams PendulumModel::default_task(int links) {
  constexpr double pi = 3.14159265358979323846;
  TaskParams t;  // 1 link: the struct's defaults
  t.x_init = 0.05;
  switch (links) {
    case 1:
      break;
    case 2:
      t.force_max = 40.0;
      t.chi_x = 3.6;
      t.chi_phi = pi / 10;
      t.max_test_error = 0.5;
      t.w_p = 0.5;
      t.max_episode_steps = 1536;
      break;
    case 3:
      t.force_max = 60.0;
      t.chi_x = 5.4;
      t.chi_phi = 3 * pi / 20;
      t.max_test_error = 0.75;
      t.w_p = 0.8;
      t.max_episode_steps = 2048;
      break;
    default:
      // Beyond the paper: continue the table's trend (force and thresholds grow with N).
      t.force_max = 20.0 * links;
      t.chi_x = 1.8 * links;
      t.chi_phi = links * pi / 20;
      t.max_test_error = 0.25 * links;
      t.w_p = 0.8;
      t.max_episode_steps = 2048;
      // 4 links: tests from +-0.01, the widest range where the LQR reference passes every test
      // (1 200 of 1 200; 31 of 70 from +-0.05 whatever the force, docs/robust.md). N >= 5 keeps
      // +-0.05, where LQR fails too: no row for them is argued yet.
      if (links == 4) t.x_init = 0.01;
  }
  return t;
}

int PendulumModel::default_substeps(int links) {
  switch (links) {
    case 1: return 1;
    case 2: return 3;
    case 3: return 6;
    default: return 2 * links;
  }
}

PendulumModel::PendulumModel(const ModelOptions& o) : PendulumModel(o, default_task(o.links)) {}

PendulumModel::PendulumModel(const ModelOptions& o, const TaskParams& task)
    : options_(o), task_(task), n_(o.links) {
  require(o.links >= 1 && o.links <= kMaxLinks, fmt::format("links must be in 1..{}, got {}", kMaxLinks, o.links));
  // Every value has a stated upper limit too (docs/reliability.md "Stated limits"): the same
  // for a config file, a policy file's metadata and the Python module, so that 1e308 is one
  // line instead of an overflowing trajectory.
  require(positive_finite(o.cart_mass) && o.cart_mass <= 1e6,
          fmt::format("cart mass must be > 0 and at most 1e6 kg, got {}", o.cart_mass));
  require(positive_finite(o.link_mass) && o.link_mass <= 1e6,
          fmt::format("link mass must be > 0 and at most 1e6 kg, got {}", o.link_mass));
  require(positive_finite(o.link_length) && o.link_length <= 1e3,
          fmt::format("link length must be > 0 and at most 1e3 m, got {}", o.link_length));
  require(std::isfinite(o.gravity) && o.gravity >= 0 && o.gravity <= 1e3,
          fmt::format("gravity must be >= 0 and at most 1e3 m/s^2, got {}", o.gravity));
  // Scales beyond 1e-3..1e3 leave the physics a 0.02 s step can resolve (and overflow the
  // energy near 1e300): stated limits rather than NaN trajectories.
  require(positive_finite(o.length_scale) && o.length_scale >= 1e-3 && o.length_scale <= 1e3,
          fmt::format("length scale must be in 1e-3..1e3, got {}", o.length_scale));
  require(positive_finite(o.mass_scale) && o.mass_scale >= 1e-3 && o.mass_scale <= 1e3,
          fmt::format("mass scale must be in 1e-3..1e3, got {}", o.mass_scale));
  require(std::isfinite(o.friction) && o.friction >= 0 && o.friction <= 1e3,
          fmt::format("friction f_rel must be >= 0 and at most 1e3, got {}", o.friction));
  require(positive_finite(o.friction_eps) && o.friction_eps <= 1e3,
          fmt::format("friction smoothing eps must be > 0 and at most 1e3, got {}", o.friction_eps));
  friction_law_ = Choice<FrictionLaw>::parse(o.friction_law, "friction law");
  integrator_ = Choice<Integrator>::parse(o.integrator, "integrator");
  require(o.rho_inf >= 0 && o.rho_inf <= 1, fmt::format("rho_inf must be in [0, 1], got {}", o.rho_inf));
  require(o.substeps >= 0 && o.substeps <= 10000,
          fmt::format("substeps must be in 1..10000 (0 = default), got {}", o.substeps));
  // Generalized-alpha: one implicit step per RL step by default, as the paper's Exudyn runs.
  if (options_.substeps == 0)
    options_.substeps = integrator_ == Integrator::kRk4 ? default_substeps(o.links) : 1;
  require(positive_finite(o.dt) && o.dt <= 1e3, fmt::format("dt must be > 0 and at most 1e3 s, got {}", o.dt));
  require(positive_finite(task.force_max) && task.force_max <= 1e6,
          fmt::format("force range must be > 0 and at most 1e6 N, got {}", task.force_max));
  require(positive_finite(task.chi_x) && task.chi_x <= 1e3, fmt::format("chi_x must be > 0 and at most 1e3 m, got {}", task.chi_x));
  require(positive_finite(task.chi_phi) && task.chi_phi <= 1e3,
          fmt::format("chi_phi must be > 0 and at most 1e3 rad, got {}", task.chi_phi));
  require(positive_finite(task.max_test_error) && task.max_test_error <= 1e6,
          fmt::format("max_test_error must be > 0 and at most 1e6, got {}", task.max_test_error));
  require(std::isfinite(task.w_p) && task.w_p >= 0 && task.w_p <= 1,
          fmt::format("w_p must be in [0, 1], got {}", task.w_p));
  require(task.max_episode_steps >= 1,
          fmt::format("max episode length must be >= 1, got {}", task.max_episode_steps));
  require(std::isfinite(task.x_init) && task.x_init >= 0 && task.x_init <= 10,
          fmt::format("x_init must be >= 0 and at most 10, got {}", task.x_init));

  // The centre of mass sits at L/2, so the inertia about the joint is at least m (L/2)^2.
  require(std::isfinite(o.link_inertia) && o.link_inertia >= 0.25 && o.link_inertia <= 1,
          fmt::format("link inertia factor must be in [0.25, 1] (I = factor m L^2 about the joint), got {}",
                      o.link_inertia));

  // Every link alike: uniform scale of length and mass; inertia about the joint c m L^2.
  const double m = o.link_mass * o.mass_scale;
  const double L = o.link_length * o.length_scale;
  link_.assign(n_, LinkParams{m, L, 0.5 * L, o.link_inertia * m * L * L});

  // Closed-form coefficients (chain_dynamics.hpp): with mu_k = sum_{j>k} m_j,
  //   a_k  = m_k l_c,k + L_k mu_k,
  //   b_kk = I_k + L_k^2 mu_k,   b_kl = L_k a_l (k < l),  b symmetric.
  total_mass_ = o.cart_mass;
  for (const auto& l : link_) total_mass_ += l.mass;
  a_.assign(n_, 0.0);
  b_.assign(static_cast<size_t>(n_) * n_, 0.0);
  friction_torque_.assign(n_, 0.0);
  for (int k = 0; k < n_; ++k) {
    double mu = 0;
    for (int j = k + 1; j < n_; ++j) mu += link_[j].mass;
    a_[k] = link_[k].mass * link_[k].com + link_[k].length * mu;
    b_[k * n_ + k] = link_[k].inertia_joint + link_[k].length * link_[k].length * mu;
    friction_torque_[k] = o.friction * link_[k].mass * o.gravity * link_[k].length;
  }
  for (int k = 0; k < n_; ++k)
    for (int l = k + 1; l < n_; ++l) b_[k * n_ + l] = b_[l * n_ + k] = link_[k].length * a_[l];
}

double PendulumModel::tip_x(const double* s) const {
  // phi > 0 is counter-clockwise, so a positive absolute angle moves the tip towards -x.
  double theta = 0, x = s[0];
  for (int j = 0; j < n_; ++j) {
    theta += s[1 + j];
    x -= link_[j].length * fixed::sin(theta);  // the reward's: the same bits on every machine
  }
  return x;
}

double PendulumModel::kinetic_energy(const double* s) const {
  const double* v = s + n_ + 1;
  // Velocity of each centre of mass built link by link from the cart's.
  double theta = 0, omega = 0, jx = v[0], jy = 0;  // joint velocity
  double T = 0.5 * options_.cart_mass * v[0] * v[0];
  for (int j = 0; j < n_; ++j) {
    theta += s[1 + j];
    omega += v[1 + j];
    const auto& l = link_[j];
    const double c = std::cos(theta), sn = std::sin(theta);
    const double cx = jx - l.com * c * omega, cy = jy - l.com * sn * omega;
    const double inertia_com = l.inertia_joint - l.mass * l.com * l.com;
    T += 0.5 * l.mass * (cx * cx + cy * cy) + 0.5 * inertia_com * omega * omega;
    jx -= l.length * c * omega;
    jy -= l.length * sn * omega;
  }
  return T;
}

double PendulumModel::potential_energy(const double* s) const {
  double theta = 0, y = 0, V = 0;
  for (int j = 0; j < n_; ++j) {
    theta += s[1 + j];
    const auto& l = link_[j];
    V += l.mass * options_.gravity * (y + l.com * std::cos(theta));
    y += l.length * std::cos(theta);
  }
  return V;
}

std::vector<std::string> PendulumModel::state_names() const {
  std::vector<std::string> names{"x"};
  for (int j = 1; j <= n_; ++j) names.push_back(fmt::format("phi{}", j));
  names.push_back("xdot");
  for (int j = 1; j <= n_; ++j) names.push_back(fmt::format("phi{}dot", j));
  return names;
}

std::string PendulumModel::describe() const {
  std::string s = fmt::format("{}-link", n_);
  if (options_.length_scale != 1.0) s += fmt::format(", length x{:g}", options_.length_scale);
  if (options_.mass_scale != 1.0) s += fmt::format(", mass x{:g}", options_.mass_scale);
  if (options_.friction != 0.0) s += fmt::format(", f_rel = {:g}", options_.friction);
  if (options_.friction != 0.0 && friction_law_ == FrictionLaw::kLinear) s += " (linear law)";
  if (integrator_ == Integrator::kGeneralizedAlpha)
    s += fmt::format(", generalized-alpha rho_inf = {:g}", options_.rho_inf);
  return s;
}

}  // namespace nlinkrl
