// Elementary functions whose every operation is written here, so that their results depend
// neither on the CPU nor on the variant (SSE2, AVX2, FMA) of libm that glibc picks when the
// program loads, nor on a vectoriser's width. A training is a function of its config and seed on
// every machine only if nothing that decides it calls a function whose last bit can differ
// between machines. Each is within a few ulp of the exact value (tests/test_fixed_math.cpp
// checks them against libm); like all of nlinkrl they are built with -ffp-contract=off.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace nlinkrl::fixed {

double exp(double x);
double expm1(double x);
double log(double x);
double pow(double base, double exponent);  // base > 0 (exp(exponent * log(base)))
double tanh(double x);
void sincos(double x, double& sin_x, double& cos_x);
double sin(double x);
double cos(double x);

// Bit casts that work for scalars and for GCC vector types alike.
template <class To, class From>
[[gnu::always_inline]] inline To bit_cast(const From& from) {
  static_assert(sizeof(To) == sizeof(From), "bit_cast needs equal sizes");
  To to;
  std::memcpy(&to, &from, sizeof to);
  return to;
}

// sin and cos of every element of x (double, or a GCC vector of doubles with the matching
// vector of long long as Bits), within 0.8 ulp of the exact values for |x| < kSinCosRange;
// outside that range (or not finite) the results are meaningless: callers check the range.
constexpr double kSinCosRange = 65536.0;
template <class V, class Bits>
[[gnu::always_inline]] inline void sincos_reduced(V x, V& sin_x, V& cos_x) {
  // x = q pi/2 + r with the integer q = round(2x/pi), |r| <= pi/4 (plus rounding): adding
  // 1.5 * 2^52 rounds to an integer and leaves q mod 4 in the low bits of the mantissa.
  constexpr double kShift = 6755399441055744.0;
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  // pi/2 split in parts of 33 bits (fdlibm's pio2_1, pio2_2, pio2_3) and the rest, so that
  // q * part is exact for |q| < 2^20.
  constexpr double kPio2_1 = 1.57079632673412561417e+00;
  constexpr double kPio2_2 = 6.07710050630396597660e-11;
  constexpr double kPio2_3 = 2.02226624871116645580e-21;
  constexpr double kPio2_3t = 8.47842766036889956997e-32;
  const V t = x * kTwoOverPi + kShift;
  const V q = t - kShift;
  const Bits quadrant = bit_cast<Bits>(t);
  // r as the unevaluated sum hi + lo (Cody-Waite).
  const V r1 = x - q * kPio2_1;  // exact
  const V p2 = q * kPio2_2;      // exact
  const V r2 = r1 - p2;
  const V e = ((r1 - r2) - p2) - (q * kPio2_3 + q * kPio2_3t);
  const V hi = r2 + e, lo = (r2 - hi) + e;
  // Minimax polynomials on [-pi/4, pi/4] with the first-order correction for lo
  // (the coefficients of fdlibm's __kernel_sin and __kernel_cos).
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const V z = hi * hi, w = z * z, v = z * hi;
  const V ps = (S2 + z * (S3 + z * S4)) + z * w * (S5 + z * S6);
  const V s = hi - ((z * (0.5 * lo - v * ps) - lo) - v * S1);
  const V pc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  const V hz = 0.5 * z, one_hz = 1.0 - hz;
  const V c = one_hz + (((1.0 - one_hz) - hz) + (z * pc - hi * lo));
  // By quadrant q mod 4: sin x = s, c, -s, -c and cos x = c, -s, -c, s.
  // (Plain bit operations: SSE2 has no 64-bit integer compare or blend.)
  const Bits swap = -(quadrant & 1);  // all ones for odd q
  const Bits sin_sign = (quadrant & 2) << 62;
  const Bits cos_sign = ((quadrant + 1) & 2) << 62;
  const Bits sb = bit_cast<Bits>(s), cb = bit_cast<Bits>(c);
  sin_x = bit_cast<V>(((cb & swap) | (sb & ~swap)) ^ sin_sign);
  cos_x = bit_cast<V>(((sb & swap) | (cb & ~swap)) ^ cos_sign);
}

// tanh in float as a rational function of x (odd degree 13 over even degree 6, the minimax
// fit Eigen uses), clamped where tanh rounds to +-1; within 4e-7 of the exact value. Inline,
// so that a loop over an array of them vectorises (util/fixed_dense.cpp is compiled with
// -fno-trapping-math for that: the select may then compute both sides; no value changes),
// each element computed exactly as the scalar expression.
inline float tanh(float x) {
  constexpr float kClamp = 7.90531110763549805f;
  const float xc = std::min(std::max(x, -kClamp), kClamp);
  constexpr float a1 = 4.89352455891786e-03f, a3 = 6.37261928875436e-04f, a5 = 1.48572235717979e-05f,
                  a7 = 5.12229709037114e-08f, a9 = -8.60467152213735e-11f, a11 = 2.00018790482477e-13f,
                  a13 = -2.76076847742355e-16f;
  constexpr float b0 = 4.89352518554385e-03f, b2 = 2.26843463243900e-03f, b4 = 1.18534705686654e-04f,
                  b6 = 1.19825839466702e-06f;
  const float x2 = xc * xc;
  float p = x2 * a13 + a11;
  p = x2 * p + a9;
  p = x2 * p + a7;
  p = x2 * p + a5;
  p = x2 * p + a3;
  p = x2 * p + a1;
  p = xc * p;
  float q = x2 * b6 + b4;
  q = x2 * q + b2;
  q = x2 * q + b0;
  const float t = p / q;  // q >= b0 > 0
  return std::abs(x) < 0.0004f ? x : t;  // tiny |x|: tanh x = x in float
}

}  // namespace nlinkrl::fixed
