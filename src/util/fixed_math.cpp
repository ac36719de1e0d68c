#include "nlinkrl/util/fixed_math.hpp"

#include <cmath>
#include <limits>

namespace nlinkrl::fixed {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// ln 2 = kLn2Hi + kLn2Lo, kLn2Hi with its low bits zero so that k * kLn2Hi is exact for
// |k| < 2^11 (the split of fdlibm's exp and log).
constexpr double kLn2Hi = 6.93147180369123816490e-01;
constexpr double kLn2Lo = 1.90821492927058770002e-10;
constexpr double kInvLn2 = 1.44269504088896338700e+00;
constexpr double kShift = 6755399441055744.0;  // 1.5 * 2^52: x + kShift - kShift rounds x

// 2^e for -1022 <= e <= 1023.
double pow2(int e) { return bit_cast<double>(static_cast<std::uint64_t>(e + 1023) << 52); }

// x = k ln 2 + r with |r| <= ln 2 / 2 (plus rounding); returns r, sets k.
double reduce(double x, int& k) {
  const double kd = (x * kInvLn2 + kShift) - kShift;
  k = static_cast<int>(kd);
  return (x - kd * kLn2Hi) - kd * kLn2Lo;
}

// exp(r) - 1 for |r| <= 0.35 by its Taylor series to r^13 (the next term is below 2^-55 r).
double expm1_reduced(double r) {
  double p = 1.0 / 6227020800.0;  // 1/13!
  const double c[] = {1.0 / 479001600.0, 1.0 / 39916800.0, 1.0 / 3628800.0, 1.0 / 362880.0,
                      1.0 / 40320.0,     1.0 / 5040.0,     1.0 / 720.0,     1.0 / 120.0,
                      1.0 / 24.0,        1.0 / 6.0,        0.5};
  for (double ci : c) p = p * r + ci;
  return r + (r * r) * p;
}

}  // namespace

double exp(double x) {
  if (!(x == x)) return x;
  if (x > 709.782712893383973096) return kInf;
  if (x < -745.133219101941108420) return 0.0;
  int k;
  const double r = reduce(x, k);
  const double p = 1.0 + expm1_reduced(r);
  // Scale by 2^k in two exact steps, so that k = 1024 and subnormal results need no branch.
  const int k1 = k / 2;
  return p * pow2(k1) * pow2(k - k1);
}

double expm1(double x) {
  if (!(x == x)) return x;
  if (x > 0.34 || x < -0.34) return x < -40.0 ? -1.0 : exp(x) - 1.0;  // no cancellation there
  return expm1_reduced(x);
}

double log(double x) {
  if (!(x > 0.0)) return x == 0.0 ? -kInf : kNaN;
  if (x == kInf) return x;
  int k = 0;
  if (x < 2.2250738585072014e-308) {  // subnormal: make it normal first
    x *= 18014398509481984.0;          // 2^54
    k = -54;
  }
  std::uint64_t bits = bit_cast<std::uint64_t>(x);
  k += static_cast<int>((bits >> 52) & 0x7ff) - 1023;
  bits = (bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL;
  double m = bit_cast<double>(bits);  // x = 2^k m, m in [1, 2)
  if (m > 1.41421356237309504880) {
    m *= 0.5;
    ++k;
  }
  // log(1 + f) = f - (f^2/2 - s (f^2/2 + R)), s = f / (2 + f), R = sum 2 s^(2n) / (2n + 1):
  // the atanh series of log((1 + s) / (1 - s)), |s| <= 0.172, to n = 11.
  const double f = m - 1.0;  // exact
  const double s = f / (2.0 + f), z = s * s;
  double R = 2.0 / 23.0;
  for (int n = 10; n >= 1; --n) R = R * z + 2.0 / (2 * n + 1);
  R *= z;
  const double hfsq = 0.5 * f * f, dk = k;
  return dk * kLn2Hi - ((hfsq - (s * (hfsq + R) + dk * kLn2Lo)) - f);
}

double pow(double base, double exponent) {
  if (exponent == 0.0) return 1.0;
  return exp(exponent * log(base));
}

double tanh(double x) {
  if (!(x == x)) return x;
  const double ax = x < 0 ? -x : x;
  if (ax > 22.0) return x < 0 ? -1.0 : 1.0;  // tanh rounds to +-1 in double
  const double em = expm1(2.0 * ax);       // tanh |x| = (e^2|x| - 1) / (e^2|x| + 1)
  const double t = em / (em + 2.0);
  return x < 0 ? -t : t;
}

void sincos(double x, double& sin_x, double& cos_x) {
  if (!(std::abs(x) < kSinCosRange)) {  // huge or not finite: libm (never in a training)
    sin_x = std::sin(x);
    cos_x = std::cos(x);
    return;
  }
  sincos_reduced<double, unsigned long long>(x, sin_x, cos_x);  // unsigned: the shifts wrap
}

double sin(double x) {
  double s, c;
  sincos(x, s, c);
  return s;
}

double cos(double x) {
  double s, c;
  sincos(x, s, c);
  return c;
}

}  // namespace nlinkrl::fixed
