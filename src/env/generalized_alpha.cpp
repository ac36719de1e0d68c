#include "nlinkrl/env/generalized_alpha.hpp"

#include <algorithm>
#include <cmath>

namespace nlinkrl {

GeneralizedAlphaParams GeneralizedAlphaParams::from_rho_inf(double rho) {
  GeneralizedAlphaParams p;
  p.alpha_m = (2 * rho - 1) / (rho + 1);
  p.alpha_f = rho / (rho + 1);
  p.gamma = 0.5 - p.alpha_m + p.alpha_f;
  const double s = 1 - p.alpha_m + p.alpha_f;
  p.beta = 0.25 * (s * s);
  return p;
}

GeneralizedAlpha::GeneralizedAlpha(const PendulumModel& model, int copies)
    : model_(model), n_(model.links() + 1), k_(copies),
      p_(GeneralizedAlphaParams::from_rho_inf(model.options().rho_inf)) {
  const size_t nk = static_cast<size_t>(n_) * k_;
  for (auto* v : {&qhat_, &vhat_, &known_, &a_, &qdd_, &x_, &r_, &r1_, &dx_}) v->assign(nk, 0.0);
  trial_.assign(2 * nk, 0.0);
  deriv_.assign(2 * nk, 0.0);
  lu_.assign(nk * n_, 0.0);
  pivot_.assign(nk, 0);
  active_.assign(k_, 0);
}

void GeneralizedAlpha::residual(ChainDynamics& dynamics, const double* forces,
                                const SpringDamperView* springs, const double* x, double* r) {
  const size_t nk = static_cast<size_t>(n_) * k_;
  for (size_t i = 0; i < nk; ++i) {
    trial_[i] = qhat_[i] + bq_ * x[i];
    trial_[nk + i] = vhat_[i] + bv_ * x[i];
  }
  dynamics.derivative(trial_.data(), forces, springs, deriv_.data());
  ++calls_;
  const double* acc = deriv_.data() + nk;  // the second half: the accelerations
  for (size_t i = 0; i < nk; ++i) r[i] = x[i] - acc[i];
}

void GeneralizedAlpha::jacobian(ChainDynamics& dynamics, const double* forces,
                                const SpringDamperView* springs) {
  // Column j by a forward difference in x_j (every copy at once: copies are independent);
  // r_ holds R(x_). Only the rate of convergence depends on this matrix, not the solution.
  const int n = n_, K = k_;
  for (int j = 0; j < n; ++j) {
    std::copy(x_.begin(), x_.end(), dx_.begin());
    double* xj = dx_.data() + static_cast<size_t>(j) * K;
    for (int k = 0; k < K; ++k) xj[k] += 1e-6 * (1 + std::abs(xj[k]));
    residual(dynamics, forces, springs, dx_.data(), r1_.data());
    for (int k = 0; k < K; ++k) {
      const size_t jk = static_cast<size_t>(j) * K + k;
      const double step = dx_[jk] - x_[jk];  // the step as represented
      double* J = lu_.data() + static_cast<size_t>(k) * n * n;
      for (int i = 0; i < n; ++i) {
        const size_t at = static_cast<size_t>(i) * K + k;
        J[i * n + j] = (r1_[at] - r_[at]) / step;
      }
    }
  }
  // LU with partial pivoting, per copy (comparisons and arithmetic only: the same on every machine).
  for (int k = 0; k < K; ++k) {
    double* J = lu_.data() + static_cast<size_t>(k) * n * n;
    int* piv = pivot_.data() + static_cast<size_t>(k) * n;
    for (int c = 0; c < n; ++c) {
      int best = c;
      for (int i = c + 1; i < n; ++i)
        if (std::abs(J[i * n + c]) > std::abs(J[best * n + c])) best = i;
      piv[c] = best;
      if (best != c)
        for (int j = 0; j < n; ++j) std::swap(J[c * n + j], J[best * n + j]);
      const double d = J[c * n + c];
      for (int i = c + 1; i < n; ++i) {
        const double l = J[i * n + c] / d;
        J[i * n + c] = l;
        for (int j = c + 1; j < n; ++j) J[i * n + j] -= l * J[c * n + j];
      }
    }
  }
}

void GeneralizedAlpha::step(ChainDynamics& dynamics, double* state, const double* forces,
                            const SpringDamperView* springs) {
  const int n = n_, K = k_;
  const size_t nk = static_cast<size_t>(n) * K;
  const int S = model_.substeps();
  const double h = model_.dt() / S, h2 = h * h;
  const double c = (1 - p_.alpha_f) / (1 - p_.alpha_m);
  bq_ = h2 * p_.beta * c;
  bv_ = h * p_.gamma * c;
  double* q = state;
  double* v = state + nk;

  // The restart: accelerations of this step's force, the algorithmic ones equal to them.
  dynamics.derivative(state, forces, springs, deriv_.data());
  ++calls_;
  std::copy(deriv_.begin() + nk, deriv_.end(), qdd_.begin());
  std::copy(qdd_.begin(), qdd_.end(), a_.begin());

  for (int sub = 0; sub < S; ++sub) {
    // The known parts of a1, q1, v1: a1 = c qdd1 + known, known = (alpha_f qdd - alpha_m a) / (1 - alpha_m).
    for (size_t i = 0; i < nk; ++i) {
      known_[i] = (p_.alpha_f * qdd_[i] - p_.alpha_m * a_[i]) / (1 - p_.alpha_m);
      qhat_[i] = q[i] + h * v[i] + h2 * (0.5 - p_.beta) * a_[i] + h2 * p_.beta * known_[i];
      vhat_[i] = v[i] + h * (1 - p_.gamma) * a_[i] + h * p_.gamma * known_[i];
    }
    std::copy(qdd_.begin(), qdd_.end(), x_.begin());  // initial guess: the last accelerations
    std::fill(active_.begin(), active_.end(), 1);

    residual(dynamics, forces, springs, x_.data(), r_.data());
    jacobian(dynamics, forces, springs);
    int it = 0;
    bool any = true;
    while (any && it < kMaxIterations) {
      ++it;
      any = false;
      for (int k = 0; k < K; ++k) {
        if (!active_[k]) continue;
        // dx = -J^{-1} R by the stored factors; then the copy's own stopping test.
        const double* J = lu_.data() + static_cast<size_t>(k) * n * n;
        const int* piv = pivot_.data() + static_cast<size_t>(k) * n;
        double y[65];
        for (int i = 0; i < n; ++i) y[i] = -r_[static_cast<size_t>(i) * K + k];
        for (int i = 0; i < n; ++i) std::swap(y[i], y[piv[i]]);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < i; ++j) y[i] -= J[i * n + j] * y[j];
        for (int i = n - 1; i >= 0; --i) {
          for (int j = i + 1; j < n; ++j) y[i] -= J[i * n + j] * y[j];
          y[i] /= J[i * n + i];
        }
        double step = 0, size = 0;
        for (int i = 0; i < n; ++i) {
          double& xi = x_[static_cast<size_t>(i) * K + k];
          xi += y[i];
          step = std::max(step, std::abs(y[i]));
          size = std::max(size, std::abs(xi));
        }
        // Converged, or not finite (a blown-up copy stops iterating; the caller sees its state).
        if (!(step > kTolerance * (1 + size))) active_[k] = 0;
        any |= active_[k] != 0;
      }
      if (!any) break;
      residual(dynamics, forces, springs, x_.data(), r_.data());
      if (it % kRefresh == 0) jacobian(dynamics, forces, springs);
    }
    iterations_ += it;

    // The new state at the solution; a1 = c qdd1 + known, qdd1 = x.
    for (size_t i = 0; i < nk; ++i) {
      q[i] = qhat_[i] + bq_ * x_[i];
      v[i] = vhat_[i] + bv_ * x_[i];
      a_[i] = c * x_[i] + known_[i];
      qdd_[i] = x_[i];
    }
  }
}

}  // namespace nlinkrl
