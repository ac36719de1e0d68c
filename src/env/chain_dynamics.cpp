#include "nlinkrl/env/chain_dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "nlinkrl/util/fixed_dense.hpp"
#include "nlinkrl/util/fixed_math.hpp"

namespace nlinkrl {
namespace {

// L copies side by side in one vector register (GCC/Clang vector extension): two with SSE2
// (every x86-64 CPU), four with AVX2 or eight with AVX-512F where the CPU has them and the
// batch is wide enough (lanes_for). Every operation is element-wise IEEE arithmetic, so each
// lane rounds exactly like the scalar expression would, whatever the width (the core library
// is built with -ffp-contract=off: no fused multiply-add even where the target has FMA).
constexpr int kMaxLanes = 8;  // scratch rows and lane constants are laid out for the widest
template <int L>
struct LaneTypes {
  typedef double Lanes __attribute__((vector_size(L * sizeof(double))));
  typedef long long Bits __attribute__((vector_size(L * sizeof(double))));  // their bits
};
template <class V>
constexpr int lanes_of = static_cast<int>(sizeof(V) / sizeof(double));

constexpr long long kAbsMask = 0x7fffffffffffffff;  // all bits but the sign

// sin and cos of every lane: util/fixed_math.hpp's kernel, the same bits in every lane and on
// every machine; outside its range (or not finite) the caller falls back to libm.
using fixed::kSinCosRange;
template <class Lanes, class Bits>
[[gnu::always_inline]] inline void sincos_lanes(Lanes x, Lanes& sin_x, Lanes& cos_x) {
  fixed::sincos_reduced<Lanes, Bits>(x, sin_x, cos_x);
}

template <typename V>
[[gnu::always_inline]] inline V splat(double x) {
  if constexpr (std::is_same_v<V, double>) {
    return x;
  } else {
    V v;
    for (int i = 0; i < lanes_of<V>; ++i) v[i] = x;
    return v;
  }
}

// The values of copies k..k+n-1 (n <= lanes of V); lanes beyond n are zero.
template <typename V>
[[gnu::always_inline]] inline V load(const double* p, int n) {
  if constexpr (std::is_same_v<V, double>) {
    return *p;
  } else {
    V v{};
    if (n == lanes_of<V>) std::memcpy(&v, p, sizeof v);
    else for (int i = 0; i < n; ++i) v[i] = p[i];
    return v;
  }
}

template <typename V>
[[gnu::always_inline]] inline void store(double* p, V v, int n) {
  if constexpr (std::is_same_v<V, double>) {
    *p = v;
  } else {
    if (n == lanes_of<V>) std::memcpy(p, &v, sizeof v);
    else for (int i = 0; i < n; ++i) p[i] = v[i];
  }
}

// Copies per register: the widest the kernels allow that the batch fills more than half of.
int lanes_for(int copies) {
#if NLINKRL_HAVE_AVX2_KERNELS
  const fixed::Kernels k = fixed::kernels();
  if (copies >= 5 && k == fixed::Kernels::kAvx512) return 8;
  if (copies >= 3 && k != fixed::Kernels::kSse2) return 4;
#endif
  (void)copies;
  return 2;
}

}  // namespace

ChainDynamics::ChainDynamics(const PendulumModel& model, int copies)
    : model_(model), n_(model.links()), k_(copies),
      padded_((copies + kMaxLanes - 1) / kMaxLanes * kMaxLanes), lanes_(lanes_for(copies)) {
  // Padding lanes hold the angle 0 (and no friction) forever: finite, never read back.
  const size_t nk = static_cast<size_t>(n_) * padded_;
  sin_.assign(nk, 0.0);
  cos_.assign(nk, 1.0);
  sign_.assign(nk, 0.0);
  // Model constants, each repeated once per vector lane: a_p (negated), g a_p, then b_pl.
  const int n = n_;
  lane_consts_.assign(static_cast<size_t>(2 * n + n * n) * kMaxLanes, 0.0);
  auto put = [&](int i, double v) { for (int l = 0; l < kMaxLanes; ++l) lane_consts_[i * kMaxLanes + l] = v; };
  for (int p = 0; p < n; ++p) {
    put(p, -model_.a()[p]);
    put(n + p, model_.gravity() * model_.a()[p]);
    for (int l = 0; l < n; ++l) put(2 * n + p * n + l, model_.b()[p * n + l]);
  }
}

void ChainDynamics::derivative(const double* state, const double* force,
                               const SpringDamperView* springs, double* deriv) {
  if (springs != nullptr && springs->stiffness == nullptr && springs->damping == nullptr)
    springs = nullptr;
#if NLINKRL_HAVE_AVX2_KERNELS
  if (lanes_ == 8) return derivative_avx512(state, force, springs, deriv);
  if (lanes_ == 4) return derivative_avx2(state, force, springs, deriv);
#endif
  derivative_at<2>(state, force, springs, deriv);
}

#if NLINKRL_HAVE_AVX2_KERNELS
[[gnu::target("avx2")]] void ChainDynamics::derivative_avx2(const double* state, const double* force,
                                                           const SpringDamperView* springs, double* deriv) {
  derivative_at<4>(state, force, springs, deriv);
}
[[gnu::target("avx512f")]] void ChainDynamics::derivative_avx512(const double* state, const double* force,
                                                                 const SpringDamperView* springs, double* deriv) {
  derivative_at<8>(state, force, springs, deriv);
}
#endif

template <int L>
[[gnu::always_inline]] inline void ChainDynamics::derivative_at(const double* state, const double* force,
                                                                const SpringDamperView* springs, double* deriv) {
  // Fixed sizes let the compiler unroll the per-copy algebra completely.
  switch (n_) {
    case 1: derivative_impl<1, L>(state, force, springs, deriv); break;
    case 2: derivative_impl<2, L>(state, force, springs, deriv); break;
    case 3: derivative_impl<3, L>(state, force, springs, deriv); break;
    case 4: derivative_impl<4, L>(state, force, springs, deriv); break;
    default: derivative_impl<0, L>(state, force, springs, deriv); break;
  }
}

template <int NT, int L>
[[gnu::always_inline]] inline void ChainDynamics::derivative_impl(const double* state, const double* force,
                                                                  const SpringDamperView* springs, double* deriv) {
  using Lanes = typename LaneTypes<L>::Lanes;
  using LaneBits = typename LaneTypes<L>::Bits;
  constexpr int kLanes = L;
  const int N = NT > 0 ? NT : n_;
  const int K = k_;
  const size_t P = static_cast<size_t>(padded_);  // row stride of the scratch arrays
  // Column i of the K x (2N+2) array: component i of every copy.
  auto col = [K](const double* p, int i) { return p + static_cast<size_t>(i) * K; };
  double* sn = sin_.data();
  double* cs = cos_.data();

  // Pass 1: sin and cos of the absolute angles theta_j = phi_1 + .. + phi_j, kLanes copies
  // at a time, into link-major scratch rows (padding lanes: theta = 0).
  // The sign bit of every lane of `inside` stays set while all its angles are within the
  // range of sincos_lanes: for doubles >= 0 (and NaN) the bit patterns order like the values.
  const LaneBits range_bits = (LaneBits)splat<Lanes>(kSinCosRange);
  LaneBits inside = ~LaneBits{};
  for (int k0 = 0; k0 < K; k0 += kLanes) {
    const int lanes = std::min(kLanes, K - k0);
    Lanes theta{};
    for (int j = 0; j < N; ++j) {
      theta += load<Lanes>(col(state, 1 + j) + k0, lanes);
      inside &= ((LaneBits)theta & kAbsMask) - range_bits;  // sign bit: |theta| < range
      Lanes s, c;
      sincos_lanes<Lanes, LaneBits>(theta, s, c);
      store(sn + j * P + k0, s, kLanes);
      store(cs + j * P + k0, c, kLanes);
    }
  }
  bool all_inside = true;
  for (int i = 0; i < kLanes; ++i) all_inside &= inside[i] < 0;
  if (!all_inside) {  // rare: huge or non-finite angles take libm (the same sums, in order)
    for (int k = 0; k < K; ++k) {
      double theta = 0;
      for (int j = 0; j < N; ++j) {
        theta += col(state, 1 + j)[k];
        if (!(std::abs(theta) < kSinCosRange)) ::sincos(theta, &sn[j * P + k], &cs[j * P + k]);
      }
    }
  }
  const bool friction = model_.options().friction > 0;
  if (friction) {
    // The regularised sign(w) of each joint's relative velocity.
    const double eps = model_.options().friction_eps;
    if (model_.friction_law() == FrictionLaw::kLinear) {
      // Exudyn's CoordinateSpringDamperExt zone: proportional for |w| <= eps, sign(w) beyond.
      for (int j = 0; j < N; ++j)
        for (int k = 0; k < K; ++k) {
          const double r = col(state, N + 2 + j)[k] / eps;
          sign_[j * P + k] = r > 1 ? 1.0 : (r < -1 ? -1.0 : r);
        }
    } else {
      for (int j = 0; j < N; ++j)
        for (int k = 0; k < K; ++k) sign_[j * P + k] = fixed::tanh(col(state, N + 2 + j)[k] / eps);
    }
  }

  // Positions' derivatives are the velocities.
  for (int i = 0; i <= N; ++i) {
    const double* v = col(state, N + 1 + i);
    double* dq = deriv + static_cast<size_t>(i) * K;
    for (int k = 0; k < K; ++k) dq[k] = v[k];
  }

  // Pass 2: the accelerations, with only the joint torques that exist (each variant inlined,
  // so a curriculum costs its few multiplications and no call or friction loads).
  // One copy (the paper's setting) is its own variant: every offset is then a constant.
  auto run = [&](auto copies) __attribute__((always_inline)) {
    constexpr int KT = decltype(copies)::value;
    if (springs != nullptr) {
      if (friction) accelerations<NT, true, true, KT, L>(state, force, springs, deriv);
      else accelerations<NT, true, false, KT, L>(state, force, springs, deriv);
    } else {
      if (friction) accelerations<NT, false, true, KT, L>(state, force, nullptr, deriv);
      else accelerations<NT, false, false, KT, L>(state, force, nullptr, deriv);
    }
  };
  if (K == 1) run(std::integral_constant<int, 1>{});
  else run(std::integral_constant<int, 0>{});
}

// One long function on purpose (~115 lines): the mass-matrix assembly, the generalized forces
// and the LDL^T solve of one block of lanes are one computation over the same locals, kept in
// one body so the compiler unrolls and vectorises it whole for N <= 4 (the hot path of every
// step; `nlinkrl bench env` times it).
template <int NT, bool kSprings, bool kFriction, int KT, int L>
__attribute__((always_inline)) inline void ChainDynamics::accelerations(const double* state, const double* force,
                                  const SpringDamperView* springs, double* deriv) {
  // Fixed N: blocks of L copies, one per vector lane. Any other N: one copy at a time.
  constexpr int kLanes = L;
  using V = std::conditional_t<(NT > 0), typename LaneTypes<L>::Lanes, double>;
  constexpr int W = NT > 0 ? kLanes : 1;
  constexpr int kMaxN = NT > 0 ? NT : 64;
  constexpr int kMax = kMaxN + 1;
  const int N = NT > 0 ? NT : n_;
  const int n = N + 1;
  const int K = KT > 0 ? KT : k_;
  const size_t P = KT == 1 ? kMaxLanes : static_cast<size_t>(padded_);
  auto col = [K](const double* p, int i) { return p + static_cast<size_t>(i) * K; };
  const double* sn = sin_.data();
  const double* cs = cos_.data();
  const double* th = sign_.data();

  // M and 1/M in every lane (local, so the stores below cannot alias them).
  const double M = model_.total_mass();
  const V inv_m = splat<V>(1.0 / M);  // D_0 = M for every copy
  // The others are read from lane_consts_ where they are used: memory operands, not registers
  // that would spill (the stores to deriv may alias them, so they are not hoisted either).
  const double* lc = lane_consts_.data();
  auto m_a = [&](int p) { return load<V>(lc + p * kMaxLanes, W); };
  auto g_a = [&](int p) { return load<V>(lc + (N + p) * kMaxLanes, W); };
  auto b_v = [&](int p, int l) { return load<V>(lc + (2 * N + p * N + l) * kMaxLanes, W); };
  constexpr bool kTorques = kSprings || kFriction;
  // The coefficients are read in place (no per-call copy); a kind not given reads zeros.
  static constexpr double kNoCoefficients[kMax] = {};
  double fr[kMaxN] = {};
  const double* k_sd = kNoCoefficients;
  const double* d_sd = kNoCoefficients;
  if constexpr (kSprings) {
    if (springs->stiffness != nullptr) k_sd = springs->stiffness;
    if (springs->damping != nullptr) d_sd = springs->damping;
  }
  if constexpr (kFriction)
    for (int j = 0; j < N; ++j) fr[j] = model_.friction_torque()[j];

  for (int k0 = 0; k0 < K; k0 += W) {
    const int lanes = std::min(W, K - k0);
    auto in = [&](int i) { return load<V>(col(state, i) + k0, lanes); };
    V s[kMaxN], c[kMaxN], w2[kMaxN];
    V omega{};
    for (int j = 0; j < N; ++j) {
      s[j] = load<V>(sn + j * P + k0, W);
      c[j] = load<V>(cs + j * P + k0, W);
      omega += in(N + 2 + j);  // absolute angular velocity
      w2[j] = omega * omega;
    }

    // Generalised forces: r[0] = Q_x, r[p + 1] = Q_p + g a_p s_p.
    V r[kMax];
    r[0] = load<V>(force + k0, lanes);
    for (int p = 0; p < N; ++p) r[p + 1] = g_a(p) * s[p];
    if constexpr (kTorques) {
      // Joint torques on the relative angles, tau[N] = 0 closes the chain. (The same
      // expression order as with both kinds present: dropping a "- 0" term changes no bit.)
      V tau[kMax];
      for (int j = 0; j < N; ++j) {
        tau[j] = V{};
        if constexpr (kSprings) tau[j] = -k_sd[j + 1] * in(1 + j) - d_sd[j + 1] * in(N + 2 + j);
        if constexpr (kFriction) {
          const V friction_j = fr[j] * load<V>(th + j * P + k0, W);
          tau[j] = kSprings ? tau[j] - friction_j : -friction_j;
        }
      }
      tau[N] = V{};
      if constexpr (kSprings) r[0] = r[0] - k_sd[0] * in(0) - d_sd[0] * in(N + 1);
      for (int p = 0; p < N; ++p) r[p + 1] = tau[p] - tau[p + 1] + r[p + 1];
    }

    // Lower triangle of the symmetric mass matrix; velocity terms of the right-hand side.
    V A[kMax][kMax];
    A[0][0] = splat<V>(M);
    for (int p = 0; p < N; ++p) {
      A[p + 1][0] = m_a(p) * c[p];
      r[0] += m_a(p) * s[p] * w2[p];
    }
    for (int p = 0; p < N; ++p) {
      for (int l = 0; l < N; ++l) {
        if (l == p) continue;  // sin(theta_p - theta_p) = 0
        const V sin_pl = s[p] * c[l] - c[p] * s[l];  // sin(theta_p - theta_l)
        r[p + 1] -= b_v(p, l) * sin_pl * w2[l];
      }
      for (int l = 0; l < p; ++l) {
        const V cos_pl = c[p] * c[l] + s[p] * s[l];  // cos(theta_p - theta_l)
        A[p + 1][l + 1] = b_v(p, l) * cos_pl;
      }
      A[p + 1][p + 1] = b_v(p, p);
    }

    // LDL^T: A = L D L^T, L unit lower triangular, stored below the diagonal of A.
    V D[kMax], inv_d[kMax];
#pragma GCC unroll 8
    for (int j = 0; j < n; ++j) {
      V dj = A[j][j];
      for (int p = 0; p < j; ++p) dj -= A[j][p] * (A[j][p] * D[p]);
      D[j] = dj;
      inv_d[j] = j == 0 ? inv_m : 1.0 / dj;
      for (int i = j + 1; i < n; ++i) {
        V lij = A[i][j];
        for (int p = 0; p < j; ++p) lij -= A[i][p] * (A[j][p] * D[p]);
        A[i][j] = lij * inv_d[j];
      }
    }
    for (int i = 0; i < n; ++i)
      for (int p = 0; p < i; ++p) r[i] -= A[i][p] * r[p];
    for (int i = 0; i < n; ++i) r[i] *= inv_d[i];
    for (int i = n - 1; i >= 0; --i)
      for (int p = i + 1; p < n; ++p) r[i] -= A[p][i] * r[p];

    // r = [xddot, thetaddot_1..N]; relative accelerations phiddot_j = thetaddot_j - thetaddot_{j-1}.
    store(deriv + static_cast<size_t>(N + 1) * K + k0, r[0], lanes);
    for (int j = 0; j < N; ++j)
      store(deriv + static_cast<size_t>(N + 2 + j) * K + k0, j == 0 ? r[1] : r[j + 1] - r[j],
            lanes);
  }
}

}  // namespace nlinkrl
