// util/fixed_math and util/fixed_dense: accurate against libm and a double-precision reference,
// and the same bits whichever path computes a dense layer.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <random>
#include <string>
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

// Runs a section at one kernel width and restores the one in use after it.
class KernelsFor {
 public:
  explicit KernelsFor(fixed::Kernels k) : before_(fixed::kernels()) { fixed::use_kernels(k); }
  ~KernelsFor() { fixed::use_kernels(before_); }
  KernelsFor(const KernelsFor&) = delete;
  KernelsFor& operator=(const KernelsFor&) = delete;

 private:
  fixed::Kernels before_;
};

// Each width this CPU runs (SSE2 always; AVX2 and AVX-512 where the CPU has them, said when not).
fixed::Kernels kernel_width() {
  const fixed::Kernels k = GENERATE(fixed::Kernels::kSse2, fixed::Kernels::kAvx2, fixed::Kernels::kAvx512);
  if (!fixed::kernels_available(k)) WARN("this CPU has no " << fixed::kernels_name(k) << ": tested at SSE2 only");
  return fixed::kernels_available(k) ? k : fixed::Kernels::kSse2;
}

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
  const KernelsFor width(kernel_width());
  INFO(fixed::kernels_name(fixed::kernels()) << " kernels");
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

namespace {

// The sums of util/fixed_dense.hpp written as plain scalar loops in the order the header
// states, element by element: the kernels (tiled, vectorised) must give exactly these bits.
void affine_in_stated_order(const Layer& l, const float* x, int n, float* y) {
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < l.rows; ++i) {
      float p[8] = {};
      for (int k = 0; k < l.cols; ++k) p[k % 8] += l.W[i * l.cols + k] * x[j * l.cols + k];
      y[j * l.rows + i] = l.b[i] + (((p[0] + p[1]) + (p[2] + p[3])) + ((p[4] + p[5]) + (p[6] + p[7])));
    }
}
void add_outer_in_stated_order(const float* d, int rows, const float* x, int cols, int n, float* dW) {
  for (int i = 0; i < rows; ++i)
    for (int k = 0; k < cols; ++k)
      for (int j = 0; j < n; ++j) dW[i * cols + k] += d[j * rows + i] * x[j * cols + k];
}
void transposed_in_stated_order(const float* W, int rows, int cols, const float* d, int n, float* out) {
  for (int j = 0; j < n; ++j)
    for (int k = 0; k < cols; ++k) {
      float s = 0.0f;
      for (int i = 0; i < rows; ++i) s += W[i * cols + k] * d[j * rows + i];
      out[j * cols + k] = s;
    }
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0;
}

}  // namespace

TEST_CASE("the dense kernels give the bits of their stated summation order", "[fixed_math][dense]") {
  const KernelsFor width(kernel_width());
  INFO(fixed::kernels_name(fixed::kernels()) << " kernels");
  // Shapes around every tile and vector width (1..9 rows or columns, 8k +- 1, the networks'
  // 64 x 64, 64 x 4..10 and 1 x 64), batches of 1 (a rollout step), odd sizes and 64.
  std::mt19937_64 rng(5);
  std::normal_distribution<float> nd(0.0f, 1.0f);
  int shapes = 0;
  for (int rows : {1, 2, 3, 4, 5, 7, 9, 13, 64})
    for (int cols : {1, 3, 4, 6, 8, 9, 10, 15, 17, 64})
      for (int n : {1, 2, 3, 5, 8, 64}) {
        const Layer l = random_layer(rows, cols, rng);
        std::vector<float> x(static_cast<size_t>(cols) * n), d(static_cast<size_t>(rows) * n);
        for (float& v : x) v = nd(rng);
        for (float& v : d) v = nd(rng);
        if (shapes % 7 == 0 && x.size() > 1) x[0] = -0.0f;  // a signed zero among the inputs
        std::vector<float> y(static_cast<size_t>(rows) * n), y_ref(y.size());
        fixed::affine(l.W.data(), l.b.data(), rows, cols, x.data(), n, y.data());
        affine_in_stated_order(l, x.data(), n, y_ref.data());
        std::vector<float> dW(l.W), dW_ref(l.W);  // accumulates onto what is there
        fixed::add_outer(d.data(), rows, x.data(), cols, n, dW.data());
        add_outer_in_stated_order(d.data(), rows, x.data(), cols, n, dW_ref.data());
        std::vector<float> out(static_cast<size_t>(cols) * n, 7.0f), out_ref(out.size());
        fixed::transposed_product(l.W.data(), rows, cols, d.data(), n, out.data());
        transposed_in_stated_order(l.W.data(), rows, cols, d.data(), n, out_ref.data());
        INFO(rows << " x " << cols << ", " << n << " columns");
        REQUIRE(same_bits(y, y_ref));
        REQUIRE(same_bits(dW, dW_ref));
        REQUIRE(same_bits(out, out_ref));
        REQUIRE(dW != l.W);  // guard: the gradient moved
        ++shapes;
      }
  CHECK(shapes == 9 * 10 * 6);
}

TEST_CASE("the layers' tanh gives the scalar fixed::tanh's bits at every width", "[fixed_math][dense]") {
  const KernelsFor width(kernel_width());
  INFO(fixed::kernels_name(fixed::kernels()) << " kernels");
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<float> u(-9.0f, 9.0f);
  // Random values, the clamp and the tiny-x branch's edges, signed zeros, infinities, NaN;
  // 1003 elements, so the vector loop's tail runs too.
  std::vector<float> v(1003);
  for (float& e : v) e = u(rng) * (u(rng) > 0 ? 1.0f : 1e-4f);
  const float specials[] = {0.0f, -0.0f, 0.0004f, -0.0004f, 0.00039999f, 7.90531110763549805f, -7.9053111f,
                            INFINITY, -INFINITY, NAN, 1e-38f, 1e-45f};
  std::copy(std::begin(specials), std::end(specials), v.begin() + 500);
  std::vector<float> expected(v.size());
  for (size_t i = 0; i < v.size(); ++i) expected[i] = fixed::tanh(v[i]);
  fixed::tanh_in_place(v.data(), v.size());
  int same = 0;
  for (size_t i = 0; i < v.size(); ++i) same += std::memcmp(&v[i], &expected[i], sizeof(float)) == 0;
  CHECK(same == static_cast<int>(v.size()));
  CHECK(v[0] != expected[1]);  // guard: the values differ from one another
}

TEST_CASE("the kernel widths: NLINKRL_KERNELS and use_kernels", "[fixed_math][dense]") {
  CHECK(fixed::kernels_available(fixed::Kernels::kSse2));
  CHECK(std::string(fixed::kernels_name(fixed::Kernels::kAvx2)) == "avx2");
  CHECK(std::string(fixed::kernels_name(fixed::Kernels::kAvx512)) == "avx512");
  const KernelsFor width(fixed::Kernels::kSse2);
  CHECK(fixed::kernels() == fixed::Kernels::kSse2);
  if (!fixed::kernels_available(fixed::Kernels::kAvx2))
    CHECK_THROWS_WITH(fixed::use_kernels(fixed::Kernels::kAvx2), Catch::Contains("no avx2"));
  if (!fixed::kernels_available(fixed::Kernels::kAvx512))
    CHECK_THROWS_WITH(fixed::use_kernels(fixed::Kernels::kAvx512), Catch::Contains("no avx512"));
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
