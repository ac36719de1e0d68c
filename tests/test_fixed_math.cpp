// util/fixed_math and util/fixed_dense: accurate against libm and a double-precision reference,
// and the same bits whichever path computes a dense layer.
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include "nlinkrl/util/fixed_dense.hpp"
#include "nlinkrl/util/fixed_math.hpp"

using namespace nlinkrl;

namespace {

// Distance in units in the last place between two finite doubles of the same sign.
double ulps(double a, double b) {
  if (a == b) return 0;
  return std::abs(a - b) / std::abs(std::nextafter(b, a) - b);
}

}  // namespace

TEST_CASE("fixed exp, expm1 and log are within a few ulp of libm", "[fixed_math]") {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> wide(-700.0, 700.0), narrow(-0.5, 0.5);
  double worst_exp = 0, worst_expm1 = 0, worst_log = 0;
  int checked = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = i % 2 ? wide(rng) : narrow(rng);
    worst_exp = std::max(worst_exp, ulps(fixed::exp(x), std::exp(x)));
    worst_expm1 = std::max(worst_expm1, ulps(fixed::expm1(x), std::expm1(x)));
    const double y = std::exp(x);  // positive, from 1e-304 to 1e304
    worst_log = std::max(worst_log, ulps(fixed::log(y), std::log(y)));
    ++checked;
  }
  REQUIRE(checked == 200000);
  // Both are within about 0.5 ulp of the exact value, so they differ by at most 1 ulp.
  CHECK(worst_exp <= 1.0);
  CHECK(worst_expm1 <= 4.0);  // beyond |x| = 0.34 it is exp(x) - 1: a few ulp
  CHECK(worst_log <= 1.0);
  // Exact cases and limits.
  CHECK(fixed::exp(0.0) == 1.0);
  CHECK(fixed::log(1.0) == 0.0);
  CHECK(fixed::log(2.0) == std::log(2.0));
  CHECK(fixed::exp(710.0) == INFINITY);
  CHECK(fixed::exp(-746.0) == 0.0);
  CHECK(fixed::exp(-740.0) > 0.0);  // subnormal results are kept
  CHECK(ulps(fixed::exp(-740.0), std::exp(-740.0)) <= 1.0);
  CHECK(ulps(fixed::log(1e-310), std::log(1e-310)) <= 1.0);  // subnormal input
  CHECK(fixed::log(0.0) == -INFINITY);
  CHECK(std::isnan(fixed::log(-1.0)));
  CHECK(std::isnan(fixed::exp(NAN)));
  CHECK(ulps(fixed::pow(0.5, 0.3), std::pow(0.5, 0.3)) <= 2.0);
  CHECK(fixed::pow(0.9, 0.0) == 1.0);
}

TEST_CASE("fixed sin, cos and tanh agree with libm", "[fixed_math]") {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> angle(-100.0, 100.0), arg(-25.0, 25.0);
  double worst_sin = 0, worst_cos = 0, worst_tanh = 0, worst_tanhf = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = angle(rng);
    double s, c;
    fixed::sincos(x, s, c);
    // Absolute error relative to the unit circle: near a zero the ulp of the result is tiny.
    worst_sin = std::max(worst_sin, std::abs(s - std::sin(x)));
    worst_cos = std::max(worst_cos, std::abs(c - std::cos(x)));
    const double t = arg(rng) * (i % 3 == 0 ? 1e-3 : 1.0);
    worst_tanh = std::max(worst_tanh, ulps(fixed::tanh(t), std::tanh(t)));
    const float tf = static_cast<float>(t);
    worst_tanhf = std::max(worst_tanhf, std::abs(static_cast<double>(fixed::tanh(tf)) - std::tanh(static_cast<double>(tf))));
  }
  CHECK(worst_sin <= 2.3e-16);
  CHECK(worst_cos <= 2.3e-16);
  CHECK(worst_tanh <= 4.0);
  CHECK(worst_tanhf <= 4e-7);  // float: a few ulp of values up to 1
  CHECK(fixed::sin(0.0) == 0.0);
  CHECK(fixed::cos(0.0) == 1.0);
  CHECK(fixed::tanh(0.0) == 0.0);
  CHECK(fixed::tanh(30.0) == 1.0);
  CHECK(fixed::tanh(-1e-5f) == -1e-5f);
  CHECK(fixed::tanh(100.0f) == Approx(1.0f).margin(1e-7));
}

namespace {

struct Layer {
  int rows, cols;
  std::vector<float> W, b;
};

Layer random_layer(int rows, int cols, std::mt19937_64& rng) {
  std::normal_distribution<float> n(0.0f, 0.3f);
  Layer l{rows, cols, std::vector<float>(rows * cols), std::vector<float>(rows)};
  for (float& w : l.W) w = n(rng);
  for (float& v : l.b) v = n(rng);
  return l;
}

}  // namespace

TEST_CASE("a dense layer gives the same bits for a column alone and in any batch", "[fixed_math][dense]") {
  std::mt19937_64 rng(3);
  std::normal_distribution<float> n(0.0f, 1.0f);
  // 64 x 64 (hidden), 64 x 6 (first layer of 2 links), 1 x 64 and 2 x 64 (outputs), 13 x 13 (tails).
  for (auto [rows, cols] : {std::pair{64, 64}, {64, 6}, {1, 64}, {2, 64}, {13, 13}}) {
    const Layer l = random_layer(rows, cols, rng);
    const int batch = 37;  // above the column path's threshold, not a multiple of 8
    std::vector<float> x(static_cast<size_t>(cols) * batch);
    for (float& v : x) v = n(rng);
    std::vector<float> y_batch(static_cast<size_t>(rows) * batch), y_one(rows);
    fixed::affine(l.W.data(), l.b.data(), rows, cols, x.data(), batch, y_batch.data());
    int identical = 0, close = 0;
    for (int j = 0; j < batch; ++j) {
      fixed::affine(l.W.data(), l.b.data(), rows, cols, x.data() + j * cols, 1, y_one.data());
      for (int i = 0; i < rows; ++i) {
        identical += y_one[i] == y_batch[j * rows + i];
        double ref = l.b[i];
        for (int k = 0; k < cols; ++k) ref += static_cast<double>(l.W[i * cols + k]) * x[j * cols + k];
        close += std::abs(y_one[i] - ref) <= 1e-5 * (1 + std::abs(ref));
      }
    }
    INFO(rows << " x " << cols);
    CHECK(identical == rows * batch);
    CHECK(close == rows * batch);
  }
}

TEST_CASE("the backward kernels match a double-precision reference", "[fixed_math][dense]") {
  std::mt19937_64 rng(4);
  std::normal_distribution<float> n(0.0f, 1.0f);
  const int rows = 9, cols = 11, batch = 5;
  std::vector<float> W(rows * cols), d(rows * batch), x(cols * batch);
  for (auto* v : {&W, &d, &x})
    for (float& e : *v) e = n(rng);
  std::vector<float> dW(rows * cols, 0.5f), db(rows, -0.25f), out(cols * batch);
  fixed::add_outer(d.data(), rows, x.data(), cols, batch, dW.data());
  fixed::add_row_sums(d.data(), rows, batch, db.data());
  fixed::transposed_product(W.data(), rows, cols, d.data(), batch, out.data());
  for (int i = 0; i < rows; ++i) {
    double sb = -0.25;
    for (int j = 0; j < batch; ++j) sb += d[j * rows + i];
    CHECK(db[i] == Approx(sb).margin(1e-5));
    for (int k = 0; k < cols; ++k) {
      double s = 0.5;
      for (int j = 0; j < batch; ++j) s += static_cast<double>(d[j * rows + i]) * x[j * cols + k];
      CHECK(dW[i * cols + k] == Approx(s).margin(1e-5));
    }
  }
  for (int j = 0; j < batch; ++j)
    for (int k = 0; k < cols; ++k) {
      double s = 0;
      for (int i = 0; i < rows; ++i) s += static_cast<double>(W[i * cols + k]) * d[j * rows + i];
      CHECK(out[j * cols + k] == Approx(s).margin(1e-5));
    }
}
