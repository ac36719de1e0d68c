#include "nlinkrl/env/pendulum_batch.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nlinkrl/util/error.hpp"
#include "nlinkrl/util/random.hpp"

namespace nlinkrl {

PendulumBatch::PendulumBatch(const PendulumModel& model, int copies, std::uint64_t seed)
    : model_(model), k_(copies), dynamics_(model_, copies > 0 ? copies : 1), rng_(seed) {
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
  if (model.integrator() == Integrator::kGeneralizedAlpha) alpha_.emplace(model_, k_);
  // Always one coefficient per part (zero = none), so a per-step hand-over never resizes.
  springs_.stiffness.assign(static_cast<size_t>(model.links()) + 1, 0.0);
  springs_.damping.assign(static_cast<size_t>(model.links()) + 1, 0.0);
}

PendulumBatch::PendulumBatch(const PendulumBatch& o) : PendulumBatch(o.model_, o.k_) {
  state_ = o.state_;
  springs_ = o.springs_;
  table_ = o.table_;
  table_row_ = o.table_row_;
  has_springs_ = o.has_springs_;
  reward_ = o.reward_;
  terminated_ = o.terminated_;
  truncated_ = o.truncated_;
  episode_steps_ = o.episode_steps_;
  rng_ = o.rng_;
}

namespace {

// True when v is empty or holds `parts` values, each finite and >= 0 (NaN fails both tests).
// Branch-free over the values: this runs before every training step.
bool valid_coefficients(const std::vector<double>& v, size_t parts) {
  if (!v.empty() && v.size() != parts) return false;
  bool ok = true;
  for (double x : v) ok &= valid_coefficient(x);
  return ok;
}

// The one-line error for coefficients valid_coefficients() rejected.
[[noreturn]] void throw_bad_coefficients(const std::vector<double>& v, size_t parts, const char* what) {
  if (v.size() != parts)
    throw UserError(fmt::format("{} needs {} values (cart + {} joints), got {}", what, parts,
                                parts - 1, v.size()));
  for (double x : v)
    if (!valid_coefficient(x))
      throw UserError(fmt::format("{} must be finite and >= 0, got {}", what, x));
  throw UserError(fmt::format("{} rejected", what));  // not reached
}

}  // namespace

void PendulumBatch::set_spring_dampers(const SpringDampers& sd) {
  // Called before every training step: validate, then copy in place; no allocation and no
  // fmt unless something is wrong, and the old coefficients stay when it throws.
  const size_t parts = static_cast<size_t>(model_.links()) + 1;
  if (!valid_coefficients(sd.stiffness, parts))
    throw_bad_coefficients(sd.stiffness, parts, "spring stiffness");
  if (!valid_coefficients(sd.damping, parts))
    throw_bad_coefficients(sd.damping, parts, "damper coefficient");
  bool any = false;
  // Element by element: for a handful of values a loop beats a call to memmove. An empty
  // vector means none of that kind: zeros.
  auto copy = [&any, parts](const std::vector<double>& from, std::vector<double>& to) {
    const bool given = !from.empty();
    for (size_t j = 0; j < parts; ++j) {
      to[j] = given ? from[j] : 0.0;
      any |= to[j] != 0.0;
    }
  };
  copy(sd.stiffness, springs_.stiffness);
  copy(sd.damping, springs_.damping);
  table_ = nullptr;
  // All-zero coefficients take the exact unassisted path (bit-identical to no curriculum).
  has_springs_ = any;
}

namespace {
// Out of line and cold: keeps the per-step hand-over below free of fmt's stack frame.
[[noreturn, gnu::cold, gnu::noinline]] void throw_no_table_row(const SpringDamperTable& table,
                                                               long row, int parts) {
  throw UserError(fmt::format("spring-damper table of {} parts and {} rows has no row {} for "
                              "{} parts", table.parts(), table.rows(), row, parts));
}
}  // namespace

void PendulumBatch::set_spring_dampers(const SpringDamperTable& table, long row) {
  const int parts = model_.links() + 1;
  if (table.parts() != parts || row < 0 || row >= table.rows()) [[unlikely]]
    throw_no_table_row(table, row, parts);
  table_ = &table;
  table_row_ = row;
  has_springs_ = table.any(row);
}

SpringDamperView PendulumBatch::coefficients() const {
  // Resolved on use, never stored: a copied batch reads its own coefficients, not the original's.
  if (table_ != nullptr) return {table_->stiffness(table_row_), table_->damping(table_row_)};
  return {springs_.stiffness.data(), springs_.damping.data()};
}

SpringDampers PendulumBatch::spring_dampers() const {
  const size_t parts = static_cast<size_t>(model_.links()) + 1;
  const SpringDamperView v = coefficients();
  return {std::vector<double>(v.stiffness, v.stiffness + parts),
          std::vector<double>(v.damping, v.damping + parts)};
}

void PendulumBatch::integrate(const double* forces) {
  const SpringDamperView view = coefficients();  // once per step, not per right-hand side
  const SpringDamperView* sd = has_springs_ ? &view : nullptr;
  if (alpha_) {
    alpha_->step(dynamics_, state_.data(), forces, sd);
    return;
  }
  const int S = model_.substeps();
  const double h = model_.dt() / S;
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
  const bool time_limit = model_.task().time_limit;
  for (int k = 0; k < k_; ++k) {
    ++episode_steps_[k];
    reward_[k] = reward_of(k);
    terminated_[k] = out_of_bounds(k) ? 1 : 0;
    truncated_[k] = (time_limit && !terminated_[k] && episode_steps_[k] >= max_len) ? 1 : 0;
  }
}

void PendulumBatch::reset(int copy) {
  const double r = model_.task().x_init;
  for (int i = 0; i < state_.cols(); ++i) state_(copy, i) = uniform(rng_, -r, r);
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
