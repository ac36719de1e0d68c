#include "nlinkrl/env/pendulum_batch.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"

namespace nlinkrl {

PendulumBatch::PendulumBatch(const PendulumModel& model, int copies, std::uint64_t seed)
    : model_(model), k_(copies), dynamics_(model, copies > 0 ? copies : 1), rng_(seed) {
  if (copies < 1) throw UserError(fmt::format("copies must be >= 1, got {}", copies));
  const int d = model.state_dim();
  state_ = Eigen::MatrixXd::Zero(k_, d);
  stage_.resize(k_, d);
  k1_.resize(k_, d);
  k2_.resize(k_, d);
  k3_.resize(k_, d);
  k4_.resize(k_, d);
  reward_ = Eigen::VectorXd::Zero(k_);
  terminated_.assign(k_, 0);
  truncated_.assign(k_, 0);
  episode_steps_.assign(k_, 0);
}

void PendulumBatch::set_spring_dampers(const SpringDampers& sd) {
  // Called before every training step: validate and copy in place, no allocation, no fmt
  // unless something is wrong; the old coefficients stay when it throws.
  const size_t parts = static_cast<size_t>(model_.links()) + 1;
  bool any = false;
  auto check = [&](const std::vector<double>& v, const char* what) {
    if (!v.empty() && v.size() != parts)
      throw UserError(fmt::format("{} needs {} values (cart + {} joints), got {}", what, parts,
                                  model_.links(), v.size()));
    for (double x : v) {
      if (!(x >= 0 && x <= std::numeric_limits<double>::max()))  // also NaN and +inf
        throw UserError(fmt::format("{} must be finite and >= 0, got {}", what, x));
      any |= x != 0;
    }
  };
  check(sd.stiffness, "spring stiffness");
  check(sd.damping, "damper coefficient");
  springs_.stiffness.assign(sd.stiffness.begin(), sd.stiffness.end());
  springs_.damping.assign(sd.damping.begin(), sd.damping.end());
  // All-zero coefficients take the exact unassisted path (bit-identical to no curriculum).
  has_springs_ = any;
}

void PendulumBatch::integrate(const double* forces) {
  const int S = model_.substeps();
  const double h = model_.dt() / S;
  const SpringDampers* sd = has_springs_ ? &springs_ : nullptr;
  double* x = state_.data();
  double* y = stage_.data();
  const Eigen::Index size = state_.size();
  for (int sub = 0; sub < S; ++sub) {
    // Classical RK4 with the force held constant over the RL step (zero-order hold).
    dynamics_.derivative(x, forces, sd, k1_.data());
    for (Eigen::Index i = 0; i < size; ++i) y[i] = x[i] + 0.5 * h * k1_.data()[i];
    dynamics_.derivative(y, forces, sd, k2_.data());
    for (Eigen::Index i = 0; i < size; ++i) y[i] = x[i] + 0.5 * h * k2_.data()[i];
    dynamics_.derivative(y, forces, sd, k3_.data());
    for (Eigen::Index i = 0; i < size; ++i) y[i] = x[i] + h * k3_.data()[i];
    dynamics_.derivative(y, forces, sd, k4_.data());
    const double* a = k1_.data();
    const double* b = k2_.data();
    const double* c = k3_.data();
    const double* d = k4_.data();
    for (Eigen::Index i = 0; i < size; ++i)
      x[i] += (h / 6.0) * (a[i] + 2.0 * b[i] + 2.0 * c[i] + d[i]);
  }
}

double PendulumBatch::reward_of(int copy) const {
  const auto& t = model_.task();
  const int N = model_.links();
  double s[2 * 64 + 2];
  for (int i = 0; i <= N; ++i) s[i] = state_(copy, i);
  double angles = 0;
  for (int j = 1; j <= N; ++j) angles += std::abs(s[j]);
  return 1.0 - t.w_p * std::abs(model_.tip_x(s)) / t.chi_x -
         (1.0 - t.w_p) * angles / (N * t.chi_phi);
}

bool PendulumBatch::out_of_bounds(int copy) const {
  const auto& t = model_.task();
  const int N = model_.links();
  for (int i = 0; i < state_.cols(); ++i)
    if (!std::isfinite(state_(copy, i))) return true;
  if (std::abs(state_(copy, 0)) > t.chi_x) return true;
  for (int j = 1; j <= N; ++j)
    if (std::abs(state_(copy, j)) > t.chi_phi) return true;
  return false;
}

void PendulumBatch::step(const double* forces) {
  integrate(forces);
  const int max_len = model_.task().max_episode_steps;
  for (int k = 0; k < k_; ++k) {
    ++episode_steps_[k];
    reward_[k] = reward_of(k);
    terminated_[k] = out_of_bounds(k) ? 1 : 0;
    truncated_[k] = (!terminated_[k] && episode_steps_[k] >= max_len) ? 1 : 0;
  }
}

void PendulumBatch::reset(int copy) {
  const double r = model_.task().x_init;
  std::uniform_real_distribution<double> u(-r, r);
  for (int i = 0; i < state_.cols(); ++i) state_(copy, i) = u(rng_);
  episode_steps_[copy] = 0;
  terminated_[copy] = truncated_[copy] = 0;
}

void PendulumBatch::reset_all() {
  for (int k = 0; k < k_; ++k) reset(k);
}

void PendulumBatch::reset_done() {
  for (int k = 0; k < k_; ++k)
    if (terminated_[k] || truncated_[k]) reset(k);
}

}  // namespace nlinkrl
