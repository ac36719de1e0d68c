#include "nlinkrl/env/chain_dynamics.hpp"

#include <cmath>

namespace nlinkrl {

ChainDynamics::ChainDynamics(const PendulumModel& model, int copies)
    : model_(model), n_(model.links()), k_(copies) {
  const size_t nk = static_cast<size_t>(n_) * k_;
  sin_.resize(nk);
  cos_.resize(nk);
  omega_.resize(nk);
  tanh_.assign(nk, 0.0);
}

void ChainDynamics::derivative(const double* state, const double* force,
                               const SpringDampers* springs, double* deriv) {
  if (springs != nullptr && springs->empty()) springs = nullptr;
  // Fixed sizes let the compiler unroll the per-copy algebra completely.
  switch (n_) {
    case 1: derivative_impl<1>(state, force, springs, deriv); break;
    case 2: derivative_impl<2>(state, force, springs, deriv); break;
    case 3: derivative_impl<3>(state, force, springs, deriv); break;
    case 4: derivative_impl<4>(state, force, springs, deriv); break;
    default: derivative_impl<0>(state, force, springs, deriv); break;
  }
}

template <int NT>
void ChainDynamics::derivative_impl(const double* state, const double* force,
                                    const SpringDampers* springs, double* deriv) {
  constexpr int kMaxN = NT > 0 ? NT : 64;
  const int N = NT > 0 ? NT : n_;
  const int K = k_;
  const double g = model_.gravity();
  const double M = model_.total_mass();
  const double* a = model_.a().data();
  const double* b = model_.b().data();
  const double* fr = model_.friction_torque().data();
  const double eps = model_.options().friction_eps;
  const bool friction = model_.options().friction > 0;

  // Column i of the K x (2N+2) array: component i of every copy.
  auto col = [K](const double* p, int i) { return p + static_cast<size_t>(i) * K; };
  double* sn = sin_.data();
  double* cs = cos_.data();
  double* om = omega_.data();
  double* th = tanh_.data();

  // Pass 1: transcendental functions, link-major (libm calls; does not vectorise).
  for (int k = 0; k < K; ++k) {
    double theta = 0, omega = 0;
    for (int j = 0; j < N; ++j) {
      theta += col(state, 1 + j)[k];
      omega += col(state, N + 2 + j)[k];
      ::sincos(theta, &sn[j * K + k], &cs[j * K + k]);
      om[j * K + k] = omega;
    }
  }
  if (friction)
    for (int j = 0; j < N; ++j)
      for (int k = 0; k < K; ++k) th[j * K + k] = std::tanh(col(state, N + 2 + j)[k] / eps);

  double k_sd[kMaxN + 1] = {}, d_sd[kMaxN + 1] = {};
  if (springs != nullptr) {
    for (int j = 0; j <= N; ++j) {
      if (!springs->stiffness.empty()) k_sd[j] = springs->stiffness[j];
      if (!springs->damping.empty()) d_sd[j] = springs->damping[j];
    }
  }

  // Positions' derivatives are the velocities.
  for (int i = 0; i <= N; ++i) {
    const double* v = col(state, N + 1 + i);
    double* dq = deriv + static_cast<size_t>(i) * K;
    for (int k = 0; k < K; ++k) dq[k] = v[k];
  }

  // Pass 2: mass matrix, right-hand side and LDL^T solve per copy (pure arithmetic).
  constexpr int kMax = kMaxN + 1;
  for (int k = 0; k < K; ++k) {
    double A[kMax][kMax];
    double r[kMax];
    double s[kMax], c[kMax], w[kMax], tau[kMax + 1];
    for (int j = 0; j < N; ++j) {
      s[j] = sn[j * K + k];
      c[j] = cs[j * K + k];
      w[j] = om[j * K + k];
    }
    // Joint torques on the relative angles, tau[N] = 0 closes the chain.
    for (int j = 0; j < N; ++j) {
      const double phi = col(state, 1 + j)[k];
      const double phidot = col(state, N + 2 + j)[k];
      tau[j] = -k_sd[j + 1] * phi - d_sd[j + 1] * phidot - fr[j] * th[j * K + k];
    }
    tau[N] = 0;
    const double x = col(state, 0)[k], xdot = col(state, N + 1)[k];

    A[0][0] = M;
    r[0] = force[k] - k_sd[0] * x - d_sd[0] * xdot;
    for (int p = 0; p < N; ++p) {
      A[0][p + 1] = A[p + 1][0] = -a[p] * c[p];
      r[0] -= a[p] * s[p] * w[p] * w[p];
    }
    for (int p = 0; p < N; ++p) {
      double rp = tau[p] - tau[p + 1] + g * a[p] * s[p];
      for (int l = 0; l < N; ++l) {
        const double cos_pl = c[p] * c[l] + s[p] * s[l];  // cos(theta_p - theta_l)
        const double sin_pl = s[p] * c[l] - c[p] * s[l];  // sin(theta_p - theta_l)
        A[p + 1][l + 1] = b[p * N + l] * cos_pl;
        rp -= b[p * N + l] * sin_pl * w[l] * w[l];
      }
      r[p + 1] = rp;
    }

    // LDL^T: A = L D L^T, L unit lower triangular, stored below the diagonal of A.
    const int n = N + 1;
    double D[kMax];
    for (int j = 0; j < n; ++j) {
      double dj = A[j][j];
      for (int p = 0; p < j; ++p) dj -= A[j][p] * A[j][p] * D[p];
      D[j] = dj;
      for (int i = j + 1; i < n; ++i) {
        double lij = A[i][j];
        for (int p = 0; p < j; ++p) lij -= A[i][p] * A[j][p] * D[p];
        A[i][j] = lij / dj;
      }
    }
    for (int i = 0; i < n; ++i)
      for (int p = 0; p < i; ++p) r[i] -= A[i][p] * r[p];
    for (int i = 0; i < n; ++i) r[i] /= D[i];
    for (int i = n - 1; i >= 0; --i)
      for (int p = i + 1; p < n; ++p) r[i] -= A[p][i] * r[p];

    // r = [xddot, thetaddot_1..N]; relative accelerations phiddot_j = thetaddot_j - thetaddot_{j-1}.
    deriv[static_cast<size_t>(N + 1) * K + k] = r[0];
    double prev = 0;
    for (int j = 0; j < N; ++j) {
      deriv[static_cast<size_t>(N + 2 + j) * K + k] = r[j + 1] - prev;
      prev = r[j + 1];
    }
  }
}

}  // namespace nlinkrl
